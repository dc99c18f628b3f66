# Builds Arduino Mega 2560 firmware with Debian's gcc-avr, avr-libc and
# arduino-core-avr through plain custom commands: the host project's compilers
# stay g++, every object has its own depfile, so an edit rebuilds one object
# and relinks.
#
# hydro_avr_find()                  sets HYDRO_AVR_FOUND, or stops the configuration
#                                   naming what is missing (see below)
# hydro_avr_core(<out_var>)         compiles the Arduino core into an archive
# hydro_avr_objects(<out_var> <subdir> SOURCES ... [DEFINES ...] [INCLUDES ...])
# hydro_avr_firmware(<name> OBJECTS ... CORE <archive>)
#                                   links <name>.elf, makes <name>.hex, checks the budget

set(HYDRO_ARDUINO_CORE_DIR /usr/share/arduino/hardware/arduino/avr/cores/arduino
    CACHE PATH "Arduino AVR core sources (Debian arduino-core-avr)")
set(HYDRO_ARDUINO_VARIANT_DIR /usr/share/arduino/hardware/arduino/avr/variants/mega
    CACHE PATH "Arduino board variant (pins_arduino.h) of the Mega 2560")
set(HYDRO_AVR_FLASH_BUDGET 32768 CACHE STRING "Firmware flash budget in bytes")
set(HYDRO_AVR_RAM_BUDGET 2048 CACHE STRING "Firmware static RAM budget in bytes")

set(HYDRO_AVR_COMMON_FLAGS
  -mmcu=atmega2560 -DF_CPU=16000000L -DARDUINO=10807 -DARDUINO_AVR_MEGA2560
  -DARDUINO_ARCH_AVR -DDECIMAL_DIG=__DECIMAL_DIG__
  # Large enough for the longest reply plus events: sending never waits.
  -DSERIAL_TX_BUFFER_SIZE=256
  -Os -flto -ffunction-sections -fdata-sections)
set(HYDRO_AVR_CXX_FLAGS -std=gnu++14 -fno-exceptions -fno-threadsafe-statics -fno-rtti)
# hydro_warnings() minus what gcc 5.4 lacks (-Wnull-dereference, -Wimplicit-fallthrough).
set(HYDRO_AVR_WARNINGS
  -Wall -Wextra -Wpedantic -Wconversion -Wsign-conversion -Wshadow -Wnon-virtual-dtor
  -Wold-style-cast -Wcast-align -Woverloaded-virtual -Wdouble-promotion -Wformat=2)
if(HYDRO_WERROR)
  list(APPEND HYDRO_AVR_WARNINGS -Werror)
endif()

# A missing toolchain is an error, not a quiet skip: without the firmware the
# MegaSim, LinkOnMegaSim, EndToEnd, DaemonOutage and demo tests are never
# registered and the test run would still pass. Opting out is explicit.
function(_hydro_avr_missing why)
  message(FATAL_ERROR "hydro firmware: ${why}.\n"
    "Run scripts/install-deps.sh, or configure with -DHYDRO_BUILD_FIRMWARE=OFF to build "
    "without the firmware, mega-sim and the tests that run them (the `gateway` preset does).")
endfunction()

function(hydro_avr_find)
  set(HYDRO_AVR_FOUND FALSE PARENT_SCOPE)
  foreach(pair GCC:avr-gcc GXX:avr-g++ GCC_AR:avr-gcc-ar OBJCOPY:avr-objcopy SIZE:avr-size)
    string(REPLACE ":" ";" pair ${pair})
    list(GET pair 0 var)
    list(GET pair 1 tool)
    find_program(HYDRO_AVR_${var} ${tool})
    if(NOT HYDRO_AVR_${var})
      _hydro_avr_missing("${tool} not found (install gcc-avr, binutils-avr)")
    endif()
  endforeach()
  if(NOT EXISTS ${HYDRO_ARDUINO_CORE_DIR}/Arduino.h OR NOT EXISTS ${HYDRO_ARDUINO_VARIANT_DIR}/pins_arduino.h)
    _hydro_avr_missing("Arduino core not found at ${HYDRO_ARDUINO_CORE_DIR} (install arduino-core-avr)")
  endif()
  execute_process(COMMAND ${HYDRO_AVR_GCC} -print-file-name=include/avr/io.h
                  OUTPUT_VARIABLE libc_probe OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(NOT EXISTS /usr/lib/avr/include/avr/io.h AND NOT EXISTS "${libc_probe}")
    _hydro_avr_missing("avr-libc not found (install avr-libc)")
  endif()
  set(HYDRO_AVR_FOUND TRUE PARENT_SCOPE)
endfunction()

# One custom command per source; `flags` is the full flag list.
function(_hydro_avr_compile src obj flags)
  get_filename_component(ext ${src} LAST_EXT)
  if(ext STREQUAL ".c")
    set(cmd ${HYDRO_AVR_GCC} -std=gnu11)
  elseif(ext STREQUAL ".S")
    set(cmd ${HYDRO_AVR_GCC} -x assembler-with-cpp)
  elseif(ext STREQUAL ".ino")
    set(cmd ${HYDRO_AVR_GXX} ${HYDRO_AVR_CXX_FLAGS} -x c++)
  else()
    set(cmd ${HYDRO_AVR_GXX} ${HYDRO_AVR_CXX_FLAGS})
  endif()
  file(RELATIVE_PATH rel ${CMAKE_BINARY_DIR} ${obj})
  add_custom_command(
    OUTPUT ${obj}
    COMMAND ${cmd} ${HYDRO_AVR_COMMON_FLAGS} ${flags} -MMD -MP -MF ${obj}.d -MT ${obj} -c ${src} -o ${obj}
    DEPENDS ${src}
    DEPFILE ${obj}.d
    COMMENT "AVR ${rel}"
    VERBATIM COMMAND_EXPAND_LISTS)
endfunction()

function(hydro_avr_core out_var)
  set(dir ${CMAKE_CURRENT_BINARY_DIR}/avr-core)
  file(MAKE_DIRECTORY ${dir})
  file(GLOB sources CONFIGURE_DEPENDS
       ${HYDRO_ARDUINO_CORE_DIR}/*.c ${HYDRO_ARDUINO_CORE_DIR}/*.cpp ${HYDRO_ARDUINO_CORE_DIR}/*.S)
  set(objects)
  foreach(src IN LISTS sources)
    get_filename_component(file ${src} NAME)
    set(obj ${dir}/${file}.o)
    # Third-party code: its warnings are not ours to fix.
    _hydro_avr_compile(${src} ${obj} "-w;-I${HYDRO_ARDUINO_CORE_DIR};-I${HYDRO_ARDUINO_VARIANT_DIR}")
    list(APPEND objects ${obj})
  endforeach()
  # An archive, so only the core objects the firmware uses are linked (a
  # directly linked Tone.o would drag its timer ISR in).
  set(archive ${dir}/libarduino-core.a)
  add_custom_command(
    OUTPUT ${archive}
    COMMAND ${CMAKE_COMMAND} -E rm -f ${archive}
    COMMAND ${HYDRO_AVR_GCC_AR} rcs ${archive} ${objects}
    DEPENDS ${objects}
    COMMENT "AVR Arduino core archive"
    VERBATIM)
  set(${out_var} ${archive} PARENT_SCOPE)
endfunction()

function(hydro_avr_objects out_var subdir)
  cmake_parse_arguments(arg "" "" "SOURCES;DEFINES;INCLUDES" ${ARGN})
  set(dir ${CMAKE_CURRENT_BINARY_DIR}/${subdir})
  file(MAKE_DIRECTORY ${dir})
  set(flags ${HYDRO_AVR_WARNINGS}
      # -I, not -isystem: avr-gcc wraps -isystem headers in extern "C".
      -I${HYDRO_ARDUINO_CORE_DIR} -I${HYDRO_ARDUINO_VARIANT_DIR})
  foreach(inc IN LISTS arg_INCLUDES)
    list(APPEND flags -I${inc})
  endforeach()
  foreach(def IN LISTS arg_DEFINES)
    list(APPEND flags -D${def})
  endforeach()
  set(objects)
  foreach(src IN LISTS arg_SOURCES)
    get_filename_component(file ${src} NAME)
    set(obj ${dir}/${file}.o)
    _hydro_avr_compile(${src} ${obj} "${flags}")
    list(APPEND objects ${obj})
  endforeach()
  set(${out_var} ${objects} PARENT_SCOPE)
endfunction()

function(hydro_avr_firmware name)
  cmake_parse_arguments(arg "" "CORE" "OBJECTS" ${ARGN})
  set(elf ${CMAKE_CURRENT_BINARY_DIR}/${name}.elf)
  set(hex ${CMAKE_CURRENT_BINARY_DIR}/${name}.hex)
  add_custom_command(
    OUTPUT ${elf}
    COMMAND ${HYDRO_AVR_GCC} ${HYDRO_AVR_COMMON_FLAGS} ${HYDRO_AVR_WARNINGS} -fuse-linker-plugin
            -Wl,--gc-sections -o ${elf} ${arg_OBJECTS} ${arg_CORE} -lm
    COMMAND ${CMAKE_COMMAND} -DSIZE=${HYDRO_AVR_SIZE} -DELF=${elf}
            -DFLASH_BUDGET=${HYDRO_AVR_FLASH_BUDGET} -DRAM_BUDGET=${HYDRO_AVR_RAM_BUDGET}
            -P ${PROJECT_SOURCE_DIR}/cmake/avr-size.cmake
    DEPENDS ${arg_OBJECTS} ${arg_CORE} ${PROJECT_SOURCE_DIR}/cmake/avr-size.cmake
    COMMENT "AVR link ${name}.elf"
    VERBATIM)
  add_custom_command(
    OUTPUT ${hex}
    COMMAND ${HYDRO_AVR_OBJCOPY} -O ihex -R .eeprom ${elf} ${hex}
    DEPENDS ${elf}
    COMMENT "AVR ${name}.hex"
    VERBATIM)
endfunction()
