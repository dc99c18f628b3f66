# The reservoir model: pure C++ (no I/O, no clock), used by mega-sim and tests.
add_library(hydro_reservoir src/chemistry.cpp src/grow.cpp src/reservoir.cpp src/sensors.cpp src/table2.cpp)
add_library(hydro::reservoir ALIAS hydro_reservoir)
target_include_directories(hydro_reservoir PUBLIC include)
target_link_libraries(hydro_reservoir PUBLIC hydro::protocol)
hydro_warnings(hydro_reservoir)

# Prints the Table II comparison used in docs/reservoir-model.md.
add_executable(reservoir-table2 tools/reservoir_table2.cpp)
target_link_libraries(reservoir-table2 PRIVATE hydro::reservoir)
hydro_warnings(reservoir-table2)

# Re-derives the calibration (prints the fitted parameters; takes ~1 s).
add_executable(reservoir-fit tools/reservoir_fit.cpp)
target_link_libraries(reservoir-fit PRIVATE hydro::reservoir)
hydro_warnings(reservoir-fit)
