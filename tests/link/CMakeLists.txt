add_executable(test_link_core session_test.cpp messages_test.cpp config_test.cpp)
target_link_libraries(test_link_core PRIVATE hydro::link GTest::gtest_main)
hydro_warnings(test_link_core)
hydro_discover_tests(test_link_core)

add_executable(test_link_pty link_pty_test.cpp)
target_link_libraries(test_link_pty PRIVATE hydro::link GTest::gtest_main util)
hydro_warnings(test_link_pty)
gtest_discover_tests(test_link_pty)

# Against the real firmware in mega-sim (needs the firmware and sim components).
if(TARGET hydro_simtest)
  add_executable(test_link_mega_sim link_mega_sim_test.cpp)
  target_link_libraries(test_link_mega_sim PRIVATE hydro::link hydro::simtest GTest::gtest_main)
  hydro_warnings(test_link_mega_sim)
  gtest_discover_tests(test_link_mega_sim DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 180)
endif()
