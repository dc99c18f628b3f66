# mega-sim: the real firmware ELF in simavr against the reservoir model.
add_subdirectory(model)

find_package(PkgConfig REQUIRED)
pkg_check_modules(SIMAVR REQUIRED IMPORTED_TARGET simavr)
find_package(nlohmann_json 3.9 REQUIRED)

# The plant around the Mega (reservoir, sensors, relays, control commands),
# without simavr: mega-sim wires it to the simulated board, control-bench
# drives it directly on a virtual clock.
add_library(hydro_sim_plant src/plant.cpp src/board_peer.cpp)
add_library(hydro::sim_plant ALIAS hydro_sim_plant)
target_include_directories(hydro_sim_plant PUBLIC include)
target_link_libraries(hydro_sim_plant PUBLIC hydro::reservoir nlohmann_json::nlohmann_json)
hydro_warnings(hydro_sim_plant)

add_executable(mega-sim src/main.cpp src/board.cpp src/pty.cpp src/options.cpp)
target_link_libraries(mega-sim PRIVATE hydro::sim_plant PkgConfig::SIMAVR)
hydro_warnings(mega-sim)
set_target_properties(mega-sim PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set(HYDRO_MEGA_SIM ${CMAKE_CURRENT_BINARY_DIR}/mega-sim CACHE INTERNAL "mega-sim executable")
