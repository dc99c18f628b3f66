add_executable(test_reservoir reservoir_test.cpp sensors_test.cpp grow_test.cpp)
target_link_libraries(test_reservoir PRIVATE hydro::reservoir GTest::gtest_main)
hydro_warnings(test_reservoir)
gtest_discover_tests(test_reservoir)

# The real firmware in mega-sim: needs the AVR build (HYDRO_FIRMWARE_ELF).
if(HYDRO_FIRMWARE_ELF AND TARGET mega-sim)
  add_subdirectory(fixture)
  add_executable(test_mega_sim mega_sim_test.cpp mega_sim_plant_test.cpp)
  target_link_libraries(test_mega_sim PRIVATE hydro::simtest hydro::reservoir GTest::gtest_main)
  hydro_warnings(test_mega_sim)
  gtest_discover_tests(test_mega_sim DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120)

  # Not a test: prints the PING round trip and the unpaced speed (README figures).
  add_executable(mega-sim-bench mega_sim_bench.cpp)
  target_link_libraries(mega-sim-bench PRIVATE hydro::simtest)
  hydro_warnings(mega-sim-bench)
endif()
