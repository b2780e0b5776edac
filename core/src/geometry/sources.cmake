perfuse_module_sources(
  RUNTIME ${CMAKE_CURRENT_LIST_DIR}/mesh.cpp
          ${CMAKE_CURRENT_LIST_DIR}/surface_divergence.cpp
          ${CMAKE_CURRENT_LIST_DIR}/rasterize_uv.cpp
          ${CMAKE_CURRENT_LIST_DIR}/bake_vertex_values.cpp
          ${CMAKE_CURRENT_LIST_DIR}/divergence_haemoglobin.cpp
  CORE_ONLY ${CMAKE_CURRENT_LIST_DIR}/read_mesh.cpp
            ${CMAKE_CURRENT_LIST_DIR}/read_obj.cpp
            ${CMAKE_CURRENT_LIST_DIR}/read_ply.cpp
            ${CMAKE_CURRENT_LIST_DIR}/write_mesh.cpp
            ${CMAKE_CURRENT_LIST_DIR}/mesh_report.cpp
            ${CMAKE_CURRENT_LIST_DIR}/vertex_normals.cpp
            ${CMAKE_CURRENT_LIST_DIR}/tangent_frame.cpp
            ${CMAKE_CURRENT_LIST_DIR}/curvature.cpp
            ${CMAKE_CURRENT_LIST_DIR}/geometry_image_metrics.cpp
            ${CMAKE_CURRENT_LIST_DIR}/geometry_image_scale_space.cpp
            ${CMAKE_CURRENT_LIST_DIR}/limit_surface.cpp
            ${CMAKE_CURRENT_LIST_DIR}/divergence_fit.cpp
            ${CMAKE_CURRENT_LIST_DIR}/texel_bake.cpp
            ${CMAKE_CURRENT_LIST_DIR}/texel_divergence.cpp
            ${CMAKE_CURRENT_LIST_DIR}/texel_curvature.cpp)
# OpenSubdiv (Far) stays private: its headers never appear in Perfuse's. perfuse_opensubdiv is not in
# the export set, so the library and include folder it names are linked by path (a static perfuse_core
# hands the path on to whoever links it, installed or not).
target_include_directories(${PERFUSE_MODULE_TARGET} PRIVATE ${OPENSUBDIV_INCLUDE_DIR})
target_link_libraries(${PERFUSE_MODULE_TARGET} PRIVATE ${OPENSUBDIV_OSDCPU_LIBRARY})
