# Shared helpers for every daemon component: config reading with JSON-path
# errors, JSON text, ISO-8601 times, the option parser of the mains, and the
# SVG writer behind hydroctl's plots.
find_package(nlohmann_json 3.9 REQUIRED)
add_library(hydro_common src/config_reader.cpp src/json_text.cpp src/svg.cpp src/time_text.cpp
            src/options.cpp)
add_library(hydro::common ALIAS hydro_common)
target_include_directories(hydro_common PUBLIC include)
target_link_libraries(hydro_common PUBLIC nlohmann_json::nlohmann_json)
hydro_warnings(hydro_common)
