# The serial protocol's shared table and codec; the firmware's AVR build
# compiles the same sources (see firmware-bridge/firmware).
add_library(hydro_protocol STATIC src/codec.cpp)
add_library(hydro::protocol ALIAS hydro_protocol)
target_include_directories(hydro_protocol PUBLIC include)
hydro_warnings(hydro_protocol)
set(HYDRO_PROTOCOL_DIR ${CMAKE_CURRENT_SOURCE_DIR} CACHE INTERNAL "hydro protocol sources")
