# The serial link to the hydro-bridge firmware: a pure protocol/session core
# and a thin Boost.Asio edge (libserialport for real ports, termios for ptys).
find_package(Boost 1.74 REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SERIALPORT REQUIRED IMPORTED_TARGET libserialport)

add_library(hydro_link
  src/wire.cpp
  src/messages.cpp
  src/session.cpp
  src/config.cpp
  src/serial_port.cpp
  src/link.cpp)
add_library(hydro::link ALIAS hydro_link)
target_include_directories(hydro_link PUBLIC include)
target_link_libraries(hydro_link
  PUBLIC hydro::common hydro::protocol Boost::headers Threads::Threads
  PRIVATE PkgConfig::SERIALPORT)
hydro_warnings(hydro_link)
