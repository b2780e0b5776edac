perfuse_add_gtest(image_test map_test.cpp io_test.cpp map_algo_test.cpp LIBS OpenImageIO::OpenImageIO)
