cmake_minimum_required(VERSION 3.25)
project(hydroctl VERSION 0.1.0 LANGUAGES C CXX)

# Components in dependency order. HYDRO_COMPONENTS lets a developer build only
# some of them (e.g. "common;fis") while another component is mid-change.
set(HYDRO_ALL_COMPONENTS common fis protocol firmware sim core alerts config link history app telemetry cli
    bench)
set(HYDRO_COMPONENTS "all" CACHE STRING "Semicolon list of components to build, or 'all'")
option(HYDRO_BUILD_FIRMWARE "Build the Mega 2560 firmware (needs gcc-avr, avr-libc, arduino-core-avr; configure fails without them unless OFF)" ON)
option(HYDRO_BUILD_TESTS "Build tests and benchmarks" ON)
option(HYDRO_WERROR "Treat warnings as errors" OFF)
# Coverage-guided fuzzing (tests/fuzz, docs/fuzzing.md): every library is
# compiled with ASan, UBSan and libFuzzer's coverage instrumentation, and the
# fuzz targets are linked with libFuzzer. Needs clang; use the "fuzz" preset
# (scripts/fuzz.sh does).
option(HYDRO_FUZZ "Build the libFuzzer targets (clang, ASan + UBSan)" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

include(cmake/Warnings.cmake)
# One result on every architecture. GCC fuses a*b+c into one FMA instruction
# (rounded once, not twice) wherever the target has one: arm64 always, x86-64
# with -march=haswell and later. ISO C++ allows it, but then the FIS's
# aggregate, its centroid and so the doses differ in the last bits between the
# amd64 build and the Pi's, and a breakpoint lands on the other side of a
# comparison (tests/fis FisExplain did on arm64). The check keeps the flag off
# targets without FMA (x86-64's baseline, armhf's VFPv3), where it would
# change no instruction.
include(CheckCXXSourceCompiles)
check_cxx_source_compiles("#ifndef __FP_FAST_FMA\n#error no FMA\n#endif\nint main() {}" HYDRO_TARGET_HAS_FMA)
if(HYDRO_TARGET_HAS_FMA)
  add_compile_options(-ffp-contract=off)
endif()
include(GNUInstallDirs)
# install() rules without a COMPONENT (hydrod, hydroctl) belong to the main
# Debian package (cmake/packaging.cmake).
set(CMAKE_INSTALL_DEFAULT_COMPONENT_NAME hydroctl)

# Imported targets are directory-scoped: find the ones every folder uses here.
find_package(nlohmann_json 3.9 REQUIRED)
find_package(Threads REQUIRED)

if(HYDRO_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "HYDRO_FUZZ needs clang (libFuzzer): cmake --preset fuzz")
  endif()
  # Instrument our code and everything it inlines; only the fuzz targets link
  # libFuzzer itself (-fsanitize=fuzzer, in tests/fuzz).
  set(HYDRO_SANITIZE -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_compile_options(${HYDRO_SANITIZE} -fsanitize=fuzzer-no-link)
  add_link_options(${HYDRO_SANITIZE})
endif()

if(HYDRO_COMPONENTS STREQUAL "all")
  set(HYDRO_COMPONENTS ${HYDRO_ALL_COMPONENTS})
endif()
function(hydro_component name dir)
  if(name IN_LIST HYDRO_COMPONENTS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endfunction()

if(HYDRO_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  if(CMAKE_CROSSCOMPILING)
    include(cmake/cross-tests.cmake)
  endif()
  include(cmake/needs-threads.cmake)
endif()

hydro_component(common    daemon/common)
hydro_component(fis       daemon/fis)
hydro_component(protocol  firmware-bridge/protocol)
hydro_component(firmware  firmware-bridge/firmware)
hydro_component(sim       firmware-bridge/sim)
hydro_component(core      daemon/core)
hydro_component(alerts    daemon/alerts)
hydro_component(config    daemon/config)
hydro_component(link      daemon/link)
hydro_component(history   daemon/history)
hydro_component(telemetry daemon/telemetry)
hydro_component(app       daemon/app)
hydro_component(cli       daemon/hydroctl)
hydro_component(bench     tests/bench/control-bench)

# Install layout and the Debian packages (scripts/package.sh).
if(NOT HYDRO_FUZZ)
  include(cmake/template-unit.cmake)
  hydro_template_unit(${PROJECT_SOURCE_DIR}/systemd/hydrod.service ${CMAKE_BINARY_DIR}/systemd/hydrod@.service)
  include(cmake/packaging.cmake)
endif()

if(HYDRO_BUILD_TESTS)
  add_subdirectory(tests)
elseif(HYDRO_FUZZ)
  enable_testing()  # ctest -L fuzz in build/fuzz
  add_subdirectory(tests/fuzz)
endif()
