find_program(RSVG_CONVERT rsvg-convert)
find_package(SQLite3 REQUIRED)
add_executable(test_hydroctl cli_test.cpp fis_cli_test.cpp history_output_test.cpp
                             history_plot_test.cpp history_db_test.cpp instance_test.cpp
                             flash_test.cpp fis_tune_test.cpp backup_test.cpp test_server.cpp)
target_link_libraries(test_hydroctl PRIVATE hydro::cli hydro::app hydro::history hydro::backup hydro::bench_loop
                                            SQLite::SQLite3 Threads::Threads GTest::gtest_main)
target_include_directories(test_hydroctl PRIVATE ${PROJECT_SOURCE_DIR}/daemon/hydroctl/src)
target_compile_definitions(test_hydroctl PRIVATE
  HYDRO_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  HYDRO_RSVG_CONVERT="${RSVG_CONVERT}"
  HYDRO_TEST_OUTPUT_DIR="${CMAKE_CURRENT_BINARY_DIR}"
  HYDRO_TEMPLATE_UNIT="${CMAKE_BINARY_DIR}/systemd/hydrod@.service"
  HYDRO_PLAIN_UNIT="${PROJECT_SOURCE_DIR}/systemd/hydrod.service")
hydro_warnings(test_hydroctl)
# These talk to a real socket served by a thread (test_server.cpp; the
# fixtures Fixture and HistoryFixture start one for every test)
# (cmake/needs-threads.cmake: skipped under qemu-user).
hydro_discover_tests(test_hydroctl NEEDS_THREADS
  Fixture.* CliTest.BrokenDaemonRepliesAreFailures CliTest.AFullServersReasonIsShown
  CliTest.RangesAreTheDaemonsAndItsReasonIsPrinted CliTest.SocketComesFromTheOption HistoryFixture.*
  HistoryPlotSpans.FiveMinutesOneDayThirtyDaysRender HistoryPlotSpans.TicksStayOnLocalHoursAcrossAClockChange
  InstanceOption.ReachesThatInstancesSocket StatusAll.OneLinePerHydrodRunningOrNot
  RestoreArchive.TarListsOursAndATarOfItsOwnIsForeign)

# --db against a real hydrod on mega-sim (needs the AVR build, like tests/app's e2e).
if(TARGET hydro_simtest AND TARGET hydrod)
  # plants_e2e_test.cpp: issue 8's plant variations end to end, and `fis tune` on a real history.
  # backup_e2e_test.cpp: a backup taken while hydrod doses, restored (issue 25).
  add_executable(test_hydroctl_e2e history_db_e2e_test.cpp plants_e2e_test.cpp backup_e2e_test.cpp)
  target_link_libraries(test_hydroctl_e2e PRIVATE hydro::simtest hydro::common nlohmann_json::nlohmann_json
                                                  SQLite::SQLite3 Threads::Threads GTest::gtest_main)
  target_include_directories(test_hydroctl_e2e PRIVATE ${PROJECT_SOURCE_DIR}/tests/app)
  target_compile_definitions(test_hydroctl_e2e PRIVATE HYDRO_HYDROD="$<TARGET_FILE:hydrod>"
                                                       HYDRO_HYDROCTL="$<TARGET_FILE:hydroctl>"
                                                       HYDRO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(test_hydroctl_e2e hydrod hydroctl)
  hydro_warnings(test_hydroctl_e2e)
  gtest_discover_tests(test_hydroctl_e2e DISCOVERY_TIMEOUT 30 PROPERTIES ${HYDRO_REALTIME_TEST} TIMEOUT 180)
endif()

# The bash completion offers what the parsers take, and the man page lists it.
add_test(NAME hydroctl.bash_completion
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/completion_test.sh
                 ${PROJECT_SOURCE_DIR}/daemon/hydroctl/completion/hydroctl.bash $<TARGET_FILE:hydroctl>)
add_test(NAME hydroctl.man_page
         COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/man_page_test.py $<TARGET_FILE:hydroctl>
                 ${PROJECT_SOURCE_DIR}/docs/man/hydroctl.1.scd)

# No path from hydroctl to the daemon's libraries (cmake --graphviz).
add_test(NAME hydroctl.link_deps
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/link_deps_test.sh ${PROJECT_SOURCE_DIR})
