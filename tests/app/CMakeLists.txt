add_executable(test_app_unit config_test.cpp control_server_test.cpp requests_test.cpp
                             calibration_test.cpp command_table_test.cpp
                             remote_commands_test.cpp vocabulary_test.cpp
                             executor_test.cpp reload_test.cpp instance_test.cpp grower_test.cpp
                             loop_lag_test.cpp rate_limit_test.cpp restore_test.cpp
                             state_dir_test.cpp)
target_link_libraries(test_app_unit PRIVATE hydro::app GTest::gtest_main)
# restore.hpp is the app's own (daemon.cpp's restart), not a public header.
target_include_directories(test_app_unit PRIVATE ${PROJECT_SOURCE_DIR}/daemon/app/src)
target_compile_definitions(test_app_unit PRIVATE HYDRO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
hydro_warnings(test_app_unit)
gtest_discover_tests(test_app_unit)

add_test(NAME app.systemd_unit
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/systemd_unit_test.sh
                 ${PROJECT_SOURCE_DIR}/systemd/hydrod.service $<TARGET_FILE:hydrod>
                 $<TARGET_FILE:hydroctl>)
add_test(NAME app.backup_timer
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/backup_timer_test.sh
                 ${PROJECT_SOURCE_DIR}/systemd/hydroctl-backup.timer
                 ${PROJECT_SOURCE_DIR}/systemd/hydroctl-backup.service $<TARGET_FILE:hydroctl>)

# End to end against the real firmware in mega-sim (needs the AVR build).
if(TARGET hydro_simtest)
  add_executable(test_app_e2e e2e_test.cpp hostile_input_test.cpp probe_health_e2e_test.cpp
                              systemd_notify_test.cpp bottle_e2e_test.cpp grow_e2e_test.cpp)
  target_link_libraries(test_app_e2e PRIVATE hydro::simtest hydro::app nlohmann_json::nlohmann_json
                                             GTest::gtest_main)
  target_compile_definitions(test_app_e2e PRIVATE HYDRO_HYDROD="$<TARGET_FILE:hydrod>"
                                                  HYDRO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(test_app_e2e hydrod)
  hydro_warnings(test_app_e2e)
  gtest_discover_tests(test_app_e2e DISCOVERY_TIMEOUT 30 PROPERTIES ${HYDRO_REALTIME_TEST} TIMEOUT 180)

  # Alerts through a webhook receiver (tests/alerts/http_receiver.py).
  add_executable(test_app_alerts_e2e alerts_e2e_test.cpp)
  target_include_directories(test_app_alerts_e2e PRIVATE ${PROJECT_SOURCE_DIR}/tests/alerts)
  target_link_libraries(test_app_alerts_e2e PRIVATE hydro::simtest nlohmann_json::nlohmann_json
                                                    GTest::gtest_main)
  target_compile_definitions(test_app_alerts_e2e PRIVATE HYDRO_HYDROD="$<TARGET_FILE:hydrod>"
                             HYDRO_SOURCE_DIR="${PROJECT_SOURCE_DIR}" HYDRO_PYTHON3="/usr/bin/python3"
                             HYDRO_ALERTS_TESTS="${PROJECT_SOURCE_DIR}/tests/alerts")
  add_dependencies(test_app_alerts_e2e hydrod)
  hydro_warnings(test_app_alerts_e2e)
  gtest_discover_tests(test_app_alerts_e2e DISCOVERY_TIMEOUT 30
                       PROPERTIES ${HYDRO_REALTIME_TEST} LABELS integration TIMEOUT 120)
endif()

if(TARGET hydro_simtest AND TARGET hydroctl)
  add_test(NAME app.demo
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/demo_test.sh ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR})
  set_tests_properties(app.demo PROPERTIES ${HYDRO_REALTIME_TEST} TIMEOUT 120)
endif()
