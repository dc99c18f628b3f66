# hydrod: the daemon's edge. hydro_app wires the pure parts (core, FIS) to the
# world (serial link, history, control socket, telemetry, systemd); hydrod is
# a thin main over it.
find_package(Boost 1.74 REQUIRED)
find_package(spdlog REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)

add_library(hydro_app
  src/alert_service.cpp
  src/backup_service.cpp
  src/control_server.cpp
  src/requests.cpp
  src/calibration.cpp
  src/calibration_service.cpp
  src/clock.cpp
  src/daemon.cpp
  src/dispatcher.cpp
  src/executor.cpp
  src/reload.cpp
  src/reports.cpp
  src/restore.cpp
  src/grower.cpp
  src/instance.cpp
  src/loop_lag.cpp
  src/rate_limit.cpp
  src/probe_health.cpp
  src/service.cpp)
add_library(hydro::app ALIAS hydro_app)
target_include_directories(hydro_app PUBLIC include)
target_link_libraries(hydro_app
  PUBLIC hydro::common hydro::config hydro::fis hydro::core hydro::link hydro::history hydro::telemetry
         hydro::alerts_delivery hydro::backup
         Boost::headers spdlog::spdlog
  PRIVATE PkgConfig::SYSTEMD)
hydro_warnings(hydro_app)

add_executable(hydrod main.cpp)
target_link_libraries(hydrod PRIVATE hydro::app)
hydro_warnings(hydrod)
# A daemon: section 8, /usr/sbin (Debian policy 9.1.1).
install(TARGETS hydrod RUNTIME DESTINATION ${CMAKE_INSTALL_SBINDIR})
