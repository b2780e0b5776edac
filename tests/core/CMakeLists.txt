perfuse_add_gtest(base_test base/atomic_file_test.cpp base/error_test.cpp)
perfuse_add_gtest(image_test image/map_test.cpp image/io_test.cpp image/map_algo_test.cpp
                  LIBS OpenImageIO::OpenImageIO)
perfuse_add_gtest(color_test color/color_config_test.cpp LIBS OpenColorIO::OpenColorIO)
perfuse_add_gtest(c_api_test c_api/c_api_test.cpp LIBS perfuse::perfuse)
set_target_properties(c_api_test PROPERTIES BUILD_RPATH $<TARGET_FILE_DIR:perfuse>)
