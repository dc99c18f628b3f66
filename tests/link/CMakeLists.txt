add_executable(test_link_core session_test.cpp messages_test.cpp config_test.cpp)
target_link_libraries(test_link_core PRIVATE hydro::link GTest::gtest_main)
hydro_warnings(test_link_core)
gtest_discover_tests(test_link_core)

add_executable(test_link_pty link_pty_test.cpp)
target_link_libraries(test_link_pty PRIVATE hydro::link GTest::gtest_main util)
hydro_warnings(test_link_pty)
target_compile_options(test_link_pty PRIVATE -Wno-null-dereference)  # see daemon/link/CMakeLists.txt
gtest_discover_tests(test_link_pty)
