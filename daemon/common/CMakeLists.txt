# Shared helpers for every daemon component: config reading with JSON-path
# errors, JSON text, ISO-8601 times, the option parser of the mains, the SVG
# writer behind hydroctl's plots, and --version.
find_package(nlohmann_json 3.9 REQUIRED)

# The version header is regenerated on every build (git describe may have
# moved) but rewritten only when it changes.
set(version_dir ${CMAKE_CURRENT_BINARY_DIR}/generated)
add_custom_target(hydro_version_info
  COMMAND ${CMAKE_COMMAND} -DHYDRO_VERSION=${PROJECT_VERSION} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DOUT=${version_dir}/hydro/common/version_info.hpp -P ${PROJECT_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${version_dir}/hydro/common/version_info.hpp
  COMMENT "" VERBATIM)

add_library(hydro_common src/config_reader.cpp src/json_text.cpp src/svg.cpp src/time_text.cpp
            src/options.cpp src/version.cpp)
add_library(hydro::common ALIAS hydro_common)
add_dependencies(hydro_common hydro_version_info)
target_include_directories(hydro_common PUBLIC include PRIVATE ${version_dir})
target_link_libraries(hydro_common PUBLIC nlohmann_json::nlohmann_json)
hydro_warnings(hydro_common)
