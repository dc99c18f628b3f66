# hydrod's config as data: every section's plain struct and its parser, and
# the composed parse of the whole file (hydro::config). No I/O beyond reading
# the file, no Asio, no broker, no database: hydroctl's `config check` links
# it without linking the daemon. The types keep the namespace of the
# component that runs on them (link, history, telemetry, app).
find_package(nlohmann_json 3.9 REQUIRED)

add_library(hydro_config src/serial.cpp src/history.cpp src/telemetry.cpp src/hydrod.cpp
                         src/instance.cpp src/secret.cpp src/alerts.cpp)
add_library(hydro::config ALIAS hydro_config)
target_include_directories(hydro_config PUBLIC include)
target_link_libraries(hydro_config PUBLIC hydro::common hydro::protocol hydro::core hydro::fis
                                          hydro::alerts
                                          nlohmann_json::nlohmann_json)
hydro_warnings(hydro_config)
