# Tests mirror the source tree: tests/<component>/ tests daemon/<component>/
# or firmware-bridge/<component>/.

# The tests that run real processes in real time (mega-sim, hydrod, mosquitto)
# take 10-70 s each, the rest milliseconds. A high COST makes ctest start them
# first, so the short ones fill the end of a parallel run instead of one long
# test running alone at the end: a clean clone has no cost data to go by.
set(HYDRO_REALTIME_TEST COST 100)
function(hydro_test_dir name dir)
  if(name IN_LIST HYDRO_COMPONENTS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endfunction()
hydro_test_dir(common    common)
hydro_test_dir(fis       fis)
hydro_test_dir(protocol  protocol)
hydro_test_dir(firmware  firmware)
hydro_test_dir(sim       sim)
hydro_test_dir(core      core)
hydro_test_dir(alerts    alerts)
hydro_test_dir(config    config)
hydro_test_dir(link      link)
hydro_test_dir(history   history)
hydro_test_dir(telemetry telemetry)
hydro_test_dir(app       app)
hydro_test_dir(cli       hydroctl)
hydro_test_dir(fis       bench)
hydro_test_dir(bench     control-bench)
# The install layout needs every installed program and the firmware.
if(TARGET hydrod AND TARGET hydroctl AND TARGET mega-sim AND HYDRO_FIRMWARE_ELF)
  add_subdirectory(packaging)
endif()
# The fuzz harnesses' corpora and regression inputs, replayed once (docs/fuzzing.md).
add_subdirectory(fuzz)

# The registered tests may not fall below the count in test-floor.txt (raise it
# with every test added). Only a deliberately partial build skips the check.
set(partial_build "")
if(NOT HYDRO_BUILD_FIRMWARE)
  set(partial_build "HYDRO_BUILD_FIRMWARE=OFF")
elseif(NOT "${HYDRO_COMPONENTS}" STREQUAL "${HYDRO_ALL_COMPONENTS}")
  set(partial_build "HYDRO_COMPONENTS=${HYDRO_COMPONENTS}")
endif()
add_test(NAME repo.test_floor
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_test_floor.sh ${CMAKE_CTEST_COMMAND}
                 ${CMAKE_BINARY_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/test-floor.txt "${partial_build}")
set_tests_properties(repo.test_floor PROPERTIES SKIP_RETURN_CODE 77)

# Every record of scripts/mutations.txt still applies to the tree (its text
# occurs once where the rule lives, its tests exist): no build, seconds. The
# mutations themselves (minutes) run in scripts/mutate.sh.
add_test(NAME repo.mutations_apply COMMAND ${PROJECT_SOURCE_DIR}/scripts/mutate.sh --check)
# ... and that check fails on a record a refactor left behind.
add_test(NAME repo.mutations_check_catches_rot
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/mutations_check_test.sh ${PROJECT_SOURCE_DIR})
