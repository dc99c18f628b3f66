# hydro::bench_loop: one closed-loop run of hydrod's Controller against the
# simulator's plant on a virtual clock (include/hydro/bench/loop.hpp). Linked
# by control-bench and by hydroctl (`fis tune`), so it needs only core, config
# and the pure plant: no app, no link, no history writer, no simavr.
# Included by both; the guard builds it once.
include_guard(GLOBAL)
include(${PROJECT_SOURCE_DIR}/firmware-bridge/sim/plant.cmake)
add_library(hydro_bench_loop ${CMAKE_CURRENT_LIST_DIR}/src/loop.cpp)
add_library(hydro::bench_loop ALIAS hydro_bench_loop)
target_include_directories(hydro_bench_loop PUBLIC ${CMAKE_CURRENT_LIST_DIR}/include)
target_link_libraries(hydro_bench_loop PUBLIC hydro::config hydro::core hydro::reservoir
                                       PRIVATE hydro::sim_plant hydro::protocol)
hydro_warnings(hydro_bench_loop)
