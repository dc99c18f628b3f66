find_package(SQLite3 REQUIRED)
find_package(PahoMqttCpp REQUIRED)
add_library(telemetry_test_support STATIC support.cpp)
target_link_libraries(telemetry_test_support PUBLIC hydro::telemetry PahoMqttCpp::paho-mqttpp3)
target_compile_definitions(telemetry_test_support PRIVATE
  HYDRO_TELEMETRY_PROBE="$<TARGET_FILE:telemetry_probe>")
hydro_warnings(telemetry_test_support)

add_executable(telemetry_probe telemetry_probe.cpp)
target_link_libraries(telemetry_probe PRIVATE hydro::telemetry)
hydro_warnings(telemetry_probe)

# Pure parts: config, command validation, payloads.
add_executable(test_telemetry_unit unit_test.cpp conventions_unit_test.cpp)
target_link_libraries(test_telemetry_unit PRIVATE telemetry_test_support GTest::gtest_main)
hydro_warnings(test_telemetry_unit)
gtest_discover_tests(test_telemetry_unit)

# Against a real mosquitto started by the tests.
add_executable(test_telemetry_mqtt mqtt_test.cpp blynk_test.cpp outage_test.cpp)
target_link_libraries(test_telemetry_mqtt PRIVATE telemetry_test_support hydro::app GTest::gtest_main)
add_dependencies(test_telemetry_mqtt telemetry_probe)
target_compile_definitions(test_telemetry_mqtt PRIVATE HYDRO_VERSION="${PROJECT_VERSION}"
                                                        HYDRO_SUPPORT_URL="${HYDRO_SUPPORT_URL}")
hydro_warnings(test_telemetry_mqtt)
gtest_discover_tests(test_telemetry_mqtt PROPERTIES ${HYDRO_REALTIME_TEST} LABELS "integration" TIMEOUT 300)

# Tests that run real hydrods against a real mosquitto: NAME from SOURCE,
# linked with the support library and LIBS, with TIMEOUT seconds.
function(hydro_telemetry_hydrod_test name source timeout)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE telemetry_test_support ${ARGN} GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests/app)
  target_compile_definitions(${name} PRIVATE HYDRO_HYDROD="$<TARGET_FILE:hydrod>")
  add_dependencies(${name} hydrod)
  hydro_warnings(${name})
  gtest_discover_tests(${name} PROPERTIES ${HYDRO_REALTIME_TEST} LABELS "integration" TIMEOUT ${timeout})
endfunction()

if(TARGET hydro::simtest AND TARGET hydrod)
  # hydrod + mega-sim (the real firmware) + mosquitto: a broker outage while dosing.
  hydro_telemetry_hydrod_test(test_telemetry_daemon_outage daemon_outage_test.cpp 300 hydro::simtest)
  # hydrod --instance east and west on one mosquitto (hydrod@.service).
  hydro_telemetry_hydrod_test(test_telemetry_instances instances_test.cpp 300)
  # Retained configs and state cleared across restarts (new device id, discovery off).
  hydro_telemetry_hydrod_test(test_telemetry_retained retained_test.cpp 300)
  # Bytes that are not UTF-8 at every entry point of a real hydrod (issue 20, item 1).
  hydro_telemetry_hydrod_test(test_telemetry_hostile hostile_test.cpp 120 hydro::simtest)
  # Alerts through Blynk's event/<code> (docs/alerts.md), queued while Blynk is down.
  hydro_telemetry_hydrod_test(test_telemetry_blynk_alerts blynk_alerts_test.cpp 120 hydro::simtest)
  # Home Assistant's entities against HA's device-class tables, their
  # templates rendered by Jinja2 (python3-jinja2), driving a real hydrod.
  hydro_telemetry_hydrod_test(test_telemetry_ha_entities ha_entities_test.cpp 120 hydro::app hydro::simtest)
  target_compile_definitions(test_telemetry_ha_entities PRIVATE
                             HYDRO_TELEMETRY_TESTS="${CMAKE_CURRENT_SOURCE_DIR}")
  # Random kills, resets, pulled links and broker restarts (scripts/chaos.sh runs it longer).
  hydro_telemetry_hydrod_test(test_telemetry_chaos chaos_test.cpp 600 hydro::simtest SQLite::SQLite3)
endif()
