perfuse_add_gtest(c_api_test c_api_test.cpp sequence_c_api_test.cpp LIBS perfuse::perfuse)
set_target_properties(c_api_test PROPERTIES BUILD_RPATH $<TARGET_FILE_DIR:perfuse>)
