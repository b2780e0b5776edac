perfuse_add_gtest(recorder_test recorder_test.cpp LIBS perfuse::capture nlohmann_json::nlohmann_json)
