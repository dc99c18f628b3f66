# Alerts (docs/alerts.md): the pure rules core, alarm events and the time in,
# notifications out. No I/O, no clock, no Asio: the delivery edge (outbox,
# channels) lives beside it and drives it.
add_library(hydro_alerts src/severity.cpp src/rules.cpp)
add_library(hydro::alerts ALIAS hydro_alerts)
target_include_directories(hydro_alerts PUBLIC include)
hydro_warnings(hydro_alerts)
