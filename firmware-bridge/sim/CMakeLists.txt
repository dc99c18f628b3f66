# mega-sim: the real firmware ELF in simavr against the reservoir model.
# The reservoir model and the plant around the Mega (no simavr): plant.cmake.
include(plant.cmake)

find_package(PkgConfig REQUIRED)
pkg_check_modules(SIMAVR REQUIRED IMPORTED_TARGET simavr)
find_package(nlohmann_json 3.9 REQUIRED)

add_executable(mega-sim src/main.cpp src/board.cpp src/pty.cpp src/options.cpp)
target_link_libraries(mega-sim PRIVATE hydro::common hydro::sim_plant PkgConfig::SIMAVR)
hydro_warnings(mega-sim)
set_target_properties(mega-sim PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set(HYDRO_MEGA_SIM ${CMAKE_CURRENT_BINARY_DIR}/mega-sim CACHE INTERNAL "mega-sim executable")
