# control-bench: hydrod's controller against the reservoir model on a virtual
# clock, for every policy in policies.json (README.md, docs/performance.md).
# The library holds everything; main is a thin wrapper, and the regression
# test (tests/control-bench) links the library.
if(NOT TARGET hydro::app OR NOT TARGET hydro::sim_plant)
  message(STATUS "control-bench: needs the app and sim components; skipped")
  return()
endif()
# The run loop is its own library (loop/), which hydroctl links too.
include(loop/loop.cmake)
add_library(hydro_control_bench src/plants.cpp src/policies.cpp src/simulate.cpp src/report.cpp src/grow.cpp src/bound.cpp src/cli.cpp)
add_library(hydro::control_bench ALIAS hydro_control_bench)
target_include_directories(hydro_control_bench PUBLIC include)
target_link_libraries(hydro_control_bench
  PUBLIC hydro::bench_loop hydro::app hydro::core hydro::reservoir
  PRIVATE hydro::common Threads::Threads)
hydro_warnings(hydro_control_bench)

add_executable(control-bench main.cpp)
target_link_libraries(control-bench PRIVATE hydro::control_bench)
target_compile_definitions(control-bench PRIVATE HYDRO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
hydro_warnings(control-bench)
