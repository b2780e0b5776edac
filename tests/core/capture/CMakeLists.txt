perfuse_add_gtest(recorder_test recorder_test.cpp LIBS perfuse::capture nlohmann_json::nlohmann_json)
perfuse_add_gtest(raw_development_test raw_development_test.cpp LIBS perfuse::capture)
perfuse_add_gtest(capture_input_limits_test input_limits_test.cpp LIBS perfuse::capture)
perfuse_add_gtest(calibration_test calibration/chart_test.cpp calibration/chart_sampling_test.cpp calibration/nnls_test.cpp calibration/homography_test.cpp calibration/spring_interpolation_test.cpp calibration/spectral_calibration_test.cpp calibration/dark_current_test.cpp calibration/skin_photo_simulation_test.cpp calibration/calibration_robustness_test.cpp calibration/camera_prior_test.cpp LIBS perfuse::capture Eigen3::Eigen OpenImageIO::OpenImageIO)
add_subdirectory(session)
perfuse_add_gtest(inversion_test inversion/delaunay_triangulation_test.cpp inversion/skin_inversion_test.cpp inversion/fold_resolution_test.cpp inversion/inversion_outputs_test.cpp inversion/invert_sequence_test.cpp inversion/table_edges_test.cpp LIBS perfuse::capture)
# The per-pixel pass again with the baseline (SSE2) kernels, which the AVX2 machines otherwise skip.
add_test(NAME inversion_test_baseline_kernels
         COMMAND inversion_test --gtest_filter=SkinInversionAccuracy.PhotoPassEqualsThePerPixelPath)
set_tests_properties(inversion_test_baseline_kernels PROPERTIES ENVIRONMENT "PERFUSE_SIMD=sse" LABELS cpp)
