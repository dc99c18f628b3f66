# Alerts (docs/alerts.md): the pure rules core, alarm events and the time in,
# notifications out. No I/O, no clock, no Asio: the delivery edge (outbox,
# channels) lives beside it and drives it.
add_library(hydro_alerts src/severity.cpp src/rules.cpp src/digest.cpp)
add_library(hydro::alerts ALIAS hydro_alerts)
target_include_directories(hydro_alerts PUBLIC include)
hydro_warnings(hydro_alerts)

# The delivery edge: the on-disk outbox (SQLite) and libcurl's HTTP and SMTP,
# on a thread of its own. hydroctl links only the pure core above.
find_package(CURL REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(spdlog REQUIRED)
add_library(hydro_alerts_delivery src/outbox.cpp src/send.cpp src/delivery.cpp)
add_library(hydro::alerts_delivery ALIAS hydro_alerts_delivery)
target_link_libraries(hydro_alerts_delivery
  PUBLIC hydro::alerts SQLite::SQLite3 Threads::Threads
  PRIVATE CURL::libcurl nlohmann_json::nlohmann_json spdlog::spdlog)
hydro_warnings(hydro_alerts_delivery)
