add_executable(test_common config_reader_test.cpp conductivity_test.cpp json_text_test.cpp options_test.cpp
                           time_text_test.cpp)
target_link_libraries(test_common PRIVATE hydro::common GTest::gtest_main)
hydro_warnings(test_common)
hydro_discover_tests(test_common)
