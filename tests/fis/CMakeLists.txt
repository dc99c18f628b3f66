find_package(PkgConfig REQUIRED)
pkg_check_modules(FUZZYLITE REQUIRED IMPORTED_TARGET fuzzylite)

# fuzzylite running our FIS: shared by the differential test and the benchmark.
add_library(hydro_fis_fuzzylite_reference STATIC fuzzylite_reference.cpp)
target_link_libraries(hydro_fis_fuzzylite_reference PUBLIC hydro::fis PkgConfig::FUZZYLITE)
hydro_warnings(hydro_fis_fuzzylite_reference)

add_executable(test_fis engine_test.cpp rules_test.cpp config_test.cpp svg_test.cpp)
target_link_libraries(test_fis PRIVATE hydro::fis GTest::gtest_main)
target_compile_definitions(test_fis PRIVATE HYDRO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
hydro_warnings(test_fis)
hydro_discover_tests(test_fis)

add_executable(test_fis_fuzzylite fuzzylite_test.cpp)
target_link_libraries(test_fis_fuzzylite PRIVATE hydro_fis_fuzzylite_reference GTest::gtest_main)
target_compile_definitions(test_fis_fuzzylite PRIVATE HYDRO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
hydro_warnings(test_fis_fuzzylite)
gtest_discover_tests(test_fis_fuzzylite)

# The real binary end to end: hydroctl fis eval --batch through a pipe.
if(TARGET hydroctl)
  add_test(NAME hydroctl_fis_batch_process
           COMMAND sh -c "printf 'ph,tds\\n10.55,324\\n' | $<TARGET_FILE:hydroctl> fis eval --config ${PROJECT_SOURCE_DIR}/config/paper.json --batch | grep -qx '10.55,324,0.000000,1800.943732,4262.410045'")
endif()
