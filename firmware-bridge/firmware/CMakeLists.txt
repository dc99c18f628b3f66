# The bridge logic as a host library (unit tested in tests/firmware) and, when
# the AVR toolchain is present, the Mega 2560 firmware built from the same
# sources: hydro-bridge.elf (active-high relays) and hydro-bridge-low.elf.
add_library(hydro_bridge STATIC src/bridge.cpp)
add_library(hydro::bridge ALIAS hydro_bridge)
target_include_directories(hydro_bridge PUBLIC include)
target_link_libraries(hydro_bridge PUBLIC hydro::protocol)
hydro_warnings(hydro_bridge)

set(HYDRO_FIRMWARE_ELF "" CACHE INTERNAL "Mega 2560 firmware, active-high relays")
set(HYDRO_FIRMWARE_ELF_LOW "" CACHE INTERNAL "Mega 2560 firmware, active-low relays")
if(NOT HYDRO_BUILD_FIRMWARE)
  return()
endif()
include(${PROJECT_SOURCE_DIR}/cmake/avr-firmware.cmake)
hydro_avr_find()
if(NOT HYDRO_AVR_FOUND)
  return()
endif()

hydro_avr_core(core)
set(includes ${CMAKE_CURRENT_SOURCE_DIR}/include ${CMAKE_CURRENT_SOURCE_DIR}/avr
    ${HYDRO_PROTOCOL_DIR}/include)
hydro_avr_objects(logic avr-logic INCLUDES ${includes}
  SOURCES ${HYDRO_PROTOCOL_DIR}/src/codec.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/bridge.cpp)
hydro_avr_objects(sketch_high avr-high INCLUDES ${includes} DEFINES HYDRO_RELAYS_ACTIVE_LOW=0
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/avr/hydro-bridge.ino)
hydro_avr_objects(sketch_low avr-low INCLUDES ${includes} DEFINES HYDRO_RELAYS_ACTIVE_LOW=1
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/avr/hydro-bridge.ino)
hydro_avr_firmware(hydro-bridge OBJECTS ${sketch_high} ${logic} CORE ${core})
hydro_avr_firmware(hydro-bridge-low OBJECTS ${sketch_low} ${logic} CORE ${core})

set(dir ${CMAKE_CURRENT_BINARY_DIR})
add_custom_target(hydro_firmware ALL
  DEPENDS ${dir}/hydro-bridge.elf ${dir}/hydro-bridge.hex
          ${dir}/hydro-bridge-low.elf ${dir}/hydro-bridge-low.hex)
set(HYDRO_FIRMWARE_ELF ${dir}/hydro-bridge.elf CACHE INTERNAL "Mega 2560 firmware, active-high relays")
set(HYDRO_FIRMWARE_ELF_LOW ${dir}/hydro-bridge-low.elf CACHE INTERNAL "Mega 2560 firmware, active-low relays")
