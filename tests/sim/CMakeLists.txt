add_executable(test_reservoir reservoir_test.cpp sensors_test.cpp)
target_link_libraries(test_reservoir PRIVATE hydro::reservoir GTest::gtest_main)
hydro_warnings(test_reservoir)
gtest_discover_tests(test_reservoir)
