# Capture sessions (docs/sessions.md): camera rig, manifest, projection, ICP, tracking, time multiplexing.
perfuse_add_gtest(session_test camera_rig_test.cpp opencv_yaml_test.cpp session_manifest_test.cpp session_projection_test.cpp
                  mesh_icp_test.cpp mesh_refinement_test.cpp cylindrical_uv_test.cpp uv_flow_test.cpp time_multiplex_test.cpp
                  project_session_test.cpp
                  LIBS perfuse::capture nlohmann_json::nlohmann_json opencv_core opencv_calib3d)
target_include_directories(session_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
perfuse_add_gtest(take_session_test take_session_test.cpp LIBS perfuse::capture)
