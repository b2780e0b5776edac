perfuse_add_gtest(color_test color_config_test.cpp LIBS OpenColorIO::OpenColorIO)
