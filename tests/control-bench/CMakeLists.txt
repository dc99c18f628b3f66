# control-bench's regression subset (quality figures, not timings).
if(NOT TARGET hydro::control_bench)
  return()
endif()
add_executable(test_control_bench control_bench_test.cpp bound_test.cpp dose_step_test.cpp grow_test.cpp)
target_link_libraries(test_control_bench PRIVATE hydro::control_bench GTest::gtest_main)
target_compile_definitions(test_control_bench PRIVATE HYDRO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
hydro_warnings(test_control_bench)
gtest_discover_tests(test_control_bench)
