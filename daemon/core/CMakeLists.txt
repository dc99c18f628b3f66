# The pure controller: sensors, control cycle, dosing policy, level control,
# alarms. No Asio, no I/O, no clock: the app feeds it events and time.
find_package(nlohmann_json 3.9 REQUIRED)
add_library(hydro_core src/sensors.cpp src/config.cpp src/controller.cpp src/controller_dosing.cpp
            src/controller_level.cpp src/controller_book.cpp src/controller_bottles.cpp src/state.cpp
            src/response.cpp src/adaptive.cpp src/profiles.cpp src/probe_health.cpp src/dose_steps.cpp
            src/drift.cpp)
add_library(hydro::core ALIAS hydro_core)
target_include_directories(hydro_core PUBLIC include)
target_link_libraries(hydro_core PUBLIC hydro::common hydro::protocol nlohmann_json::nlohmann_json)
hydro_warnings(hydro_core)
