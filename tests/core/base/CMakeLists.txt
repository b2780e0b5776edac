perfuse_add_gtest(base_test atomic_file_test.cpp error_test.cpp file_kind_test.cpp frame_list_test.cpp quantile_test.cpp
                  sequence_test.cpp input_limits_test.cpp)
