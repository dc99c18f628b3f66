add_executable(test_core sensors_test.cpp config_test.cpp controller_test.cpp state_test.cpp)
target_link_libraries(test_core PRIVATE hydro::core GTest::gtest_main)
hydro_warnings(test_core)
gtest_discover_tests(test_core)
