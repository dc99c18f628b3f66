# The alert rules and the daily digest (pure, virtual clock) and the docs'
# severity table.
add_executable(test_alerts rules_test.cpp digest_test.cpp)
target_link_libraries(test_alerts PRIVATE hydro::alerts GTest::gtest_main)
hydro_warnings(test_alerts)
hydro_discover_tests(test_alerts)

# docs/alerts.md lists the severity of every alarm code hydrod raises.
add_test(NAME alerts.severity_docs
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/severity_docs_test.sh ${PROJECT_SOURCE_DIR})

# The `alerts` config section.
add_executable(test_alerts_config config_test.cpp)
target_link_libraries(test_alerts_config PRIVATE hydro::config GTest::gtest_main)
hydro_warnings(test_alerts_config)
hydro_discover_tests(test_alerts_config)

# The delivery edge against real receivers on loopback (http.server, aiosmtpd).
if(TARGET hydro::alerts_delivery)
  find_package(spdlog REQUIRED)
  add_executable(test_alerts_delivery delivery_test.cpp)
  target_link_libraries(test_alerts_delivery PRIVATE hydro::alerts_delivery spdlog::spdlog
                                                     nlohmann_json::nlohmann_json GTest::gtest_main)
  # Debian's python3, which has python3-aiosmtpd.
  target_compile_definitions(test_alerts_delivery PRIVATE HYDRO_PYTHON3="/usr/bin/python3"
                             HYDRO_ALERTS_TESTS="${CMAKE_CURRENT_SOURCE_DIR}")
  hydro_warnings(test_alerts_delivery)
  gtest_discover_tests(test_alerts_delivery PROPERTIES LABELS "integration;needs_threads"
                       TIMEOUT 60)
endif()
