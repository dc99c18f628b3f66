# Telemetry edge of hydrod: MQTT (+ Home Assistant discovery) and Blynk IoT.
find_package(PahoMqttCpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(Boost 1.74 REQUIRED COMPONENTS system)
add_library(hydro_telemetry
  src/command.cpp src/payloads.cpp src/retained.cpp src/blynk_diag.cpp src/link.cpp
  src/telemetry.cpp)
add_library(hydro::telemetry ALIAS hydro_telemetry)
target_include_directories(hydro_telemetry PUBLIC include)
target_link_libraries(hydro_telemetry
  PUBLIC hydro::common hydro::config Boost::system
  PRIVATE PahoMqttCpp::paho-mqttpp3 spdlog::spdlog)
# Home Assistant shows it as the origin's support link of every entity
# (docs/mqtt.md). Empty by default, so left out: the project has no public
# home to point at; a distributor sets their own.
set(HYDRO_SUPPORT_URL "" CACHE STRING
    "support_url of the origin block in Home Assistant discovery")
target_compile_definitions(hydro_telemetry PRIVATE HYDRO_VERSION="${PROJECT_VERSION}"
                                                   HYDRO_SUPPORT_URL="${HYDRO_SUPPORT_URL}")
hydro_warnings(hydro_telemetry)
