# Capture sessions (docs/sessions.md): camera rig imports, the session manifest, Embree projection into
# UV space with Unstructured Lumigraph blending, the synthetic session, ICP, optical-flow tracking, time
# multiplexing, and a recorder take made into a session (recorded_take.cpp, take_session.cpp). Embree and
# OpenCV are linked here, never by the runtime core.
target_sources(perfuse_capture PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/camera_rig.cpp
  ${CMAKE_CURRENT_LIST_DIR}/cylindrical_uv.cpp
  ${CMAKE_CURRENT_LIST_DIR}/embree_scene.cpp
  ${CMAKE_CURRENT_LIST_DIR}/mesh_icp.cpp
  ${CMAKE_CURRENT_LIST_DIR}/mesh_refinement.cpp
  ${CMAKE_CURRENT_LIST_DIR}/opencv_yaml.cpp
  ${CMAKE_CURRENT_LIST_DIR}/manifest_json.cpp
  ${CMAKE_CURRENT_LIST_DIR}/session_manifest.cpp
  ${CMAKE_CURRENT_LIST_DIR}/recorded_take.cpp
  ${CMAKE_CURRENT_LIST_DIR}/project_session.cpp
  ${CMAKE_CURRENT_LIST_DIR}/session_projection.cpp
  ${CMAKE_CURRENT_LIST_DIR}/session_simulation.cpp
  ${CMAKE_CURRENT_LIST_DIR}/take_chunks.cpp
  ${CMAKE_CURRENT_LIST_DIR}/take_session.cpp
  ${CMAKE_CURRENT_LIST_DIR}/time_multiplex.cpp
  ${CMAKE_CURRENT_LIST_DIR}/uv_flow.cpp)
target_include_directories(perfuse_capture SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(perfuse_capture PRIVATE embree opencv_core opencv_imgproc opencv_video opencv_calib3d
                      Eigen3::Eigen)
