add_executable(test_firmware bridge_test.cpp)
target_link_libraries(test_firmware PRIVATE hydro::bridge GTest::gtest_main)
hydro_warnings(test_firmware)
gtest_discover_tests(test_firmware)
