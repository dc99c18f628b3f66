find_program(RSVG_CONVERT rsvg-convert)
add_executable(test_hydroctl cli_test.cpp history_output_test.cpp history_plot_test.cpp
                             history_db_test.cpp test_server.cpp)
target_link_libraries(test_hydroctl PRIVATE hydro::cli hydro::app hydro::history Threads::Threads GTest::gtest_main)
target_include_directories(test_hydroctl PRIVATE ${PROJECT_SOURCE_DIR}/daemon/hydroctl/src)
target_compile_definitions(test_hydroctl PRIVATE
  HYDRO_RSVG_CONVERT="${RSVG_CONVERT}"
  HYDRO_TEST_OUTPUT_DIR="${CMAKE_CURRENT_BINARY_DIR}")
hydro_warnings(test_hydroctl)
gtest_discover_tests(test_hydroctl)
