# The simulator's pure parts: the reservoir model (model/) and the plant
# around the Mega (reservoir, sensors, relays, control commands), without
# simavr: mega-sim wires it to the simulated board, control-bench and
# `hydroctl fis tune` drive it directly on a virtual clock. Included by this
# directory's CMakeLists.txt and, for a build without the sim component (no
# simavr, e.g. armhf), by hydro::bench_loop's (tests/bench/control-bench/loop).
include_guard(GLOBAL)
add_subdirectory(${CMAKE_CURRENT_LIST_DIR}/model ${CMAKE_BINARY_DIR}/firmware-bridge/sim/model)
add_library(hydro_sim_plant ${CMAKE_CURRENT_LIST_DIR}/src/plant.cpp ${CMAKE_CURRENT_LIST_DIR}/src/board_peer.cpp)
add_library(hydro::sim_plant ALIAS hydro_sim_plant)
target_include_directories(hydro_sim_plant PUBLIC ${CMAKE_CURRENT_LIST_DIR}/include)
target_link_libraries(hydro_sim_plant PUBLIC hydro::reservoir nlohmann_json::nlohmann_json)
hydro_warnings(hydro_sim_plant)
