add_executable(test_core sensors_test.cpp config_test.cpp controller_test.cpp cycle_rules_test.cpp
                         done_test.cpp fill_test.cpp level_test.cpp manual_water_test.cpp response_test.cpp
                         state_test.cpp profiles_test.cpp probe_health_test.cpp refill_test.cpp
                         bottle_test.cpp drift_test.cpp)
target_link_libraries(test_core PRIVATE hydro::core GTest::gtest_main)
hydro_warnings(test_core)
hydro_discover_tests(test_core)

# With the real FIS, when that component is part of the build.
if(TARGET hydro::fis)
  add_executable(test_core_paper_fis paper_fis_test.cpp)
  target_link_libraries(test_core_paper_fis PRIVATE hydro::core hydro::fis GTest::gtest_main)
  hydro_warnings(test_core_paper_fis)
  target_compile_definitions(test_core_paper_fis PRIVATE HYDRO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  hydro_discover_tests(test_core_paper_fis)
endif()

# Adaptive dosing in closed loop on the calibrated reservoir model.
if(TARGET hydro::fis AND TARGET hydro::reservoir)
  add_executable(test_core_adaptive adaptive_test.cpp dose_step_test.cpp manual_water_plant_test.cpp)
  target_link_libraries(test_core_adaptive PRIVATE hydro::core hydro::fis hydro::reservoir
                                                   GTest::gtest_main)
  hydro_warnings(test_core_adaptive)
  target_compile_definitions(test_core_adaptive PRIVATE HYDRO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(test_core_adaptive)
endif()
