# Fuzz targets (docs/fuzzing.md). One harness per parser that takes outside
# input, in a tree mirroring the source; scripts/fuzz.sh lists them from the
# hydro_fuzz_target() lines below.
#
# Two builds of the same harnesses:
#  - HYDRO_FUZZ=ON (clang, preset "fuzz"): fuzz_<name>, a libFuzzer binary
#    under ASan + UBSan, plus a ctest "fuzz.<name>" (label "fuzz") that fuzzes
#    it for HYDRO_FUZZ_SECONDS on its committed corpus (scripts/fuzz.sh);
#  - the normal test build (gcc): fuzz_replay_<name>, the harness with a main
#    that runs every committed corpus and regression input once, as the ctest
#    "fuzz_replay.<name>", so the inputs that once crashed stay fixed.
set(HYDRO_FUZZ_SECONDS 10 CACHE STRING "Seconds each fuzz.<name> ctest fuzzes its target")

set(corpus_root ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
set(regression_root ${CMAKE_CURRENT_SOURCE_DIR}/regressions)

if(NOT HYDRO_FUZZ)
  add_library(hydro_fuzz_replay OBJECT replay_main.cpp)
  hydro_warnings(hydro_fuzz_replay)
endif()

function(hydro_fuzz_target name source)
  cmake_parse_arguments(F "" "" "LIBS;INCLUDES" ${ARGN})
  foreach(lib IN LISTS F_LIBS)
    if(NOT TARGET ${lib})
      return()  # a component left out of HYDRO_COMPONENTS
    endif()
  endforeach()
  if(HYDRO_FUZZ)
    set(exe fuzz_${name})
    add_executable(${exe} ${source})
    target_link_options(${exe} PRIVATE -fsanitize=fuzzer)
  else()
    set(exe fuzz_replay_${name})
    add_executable(${exe} ${source} $<TARGET_OBJECTS:hydro_fuzz_replay>)
  endif()
  target_link_libraries(${exe} PRIVATE ${F_LIBS})
  target_include_directories(${exe} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${F_INCLUDES})
  hydro_warnings(${exe})
  if(HYDRO_FUZZ)
    # scripts/fuzz.sh owns how a target runs (corpora, dictionary, options).
    add_test(NAME fuzz.${name}
             COMMAND ${PROJECT_SOURCE_DIR}/scripts/fuzz.sh ${name} ${HYDRO_FUZZ_SECONDS} --no-build)
    set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz TIMEOUT 600)
  else()
    set(inputs ${corpus_root}/${name})
    if(EXISTS ${regression_root}/${name})
      list(APPEND inputs ${regression_root}/${name})
    endif()
    add_test(NAME fuzz_replay.${name} COMMAND ${exe} ${inputs})
  endif()
endfunction()

# name                       harness                              libraries
hydro_fuzz_target(protocol_codec  protocol/codec_fuzz.cpp         LIBS hydro::protocol)
hydro_fuzz_target(firmware_bridge firmware/bridge_fuzz.cpp        LIBS hydro::bridge)
hydro_fuzz_target(link_reply      link/reply_fuzz.cpp             LIBS hydro::link)
hydro_fuzz_target(link_session    link/session_fuzz.cpp           LIBS hydro::link
                  INCLUDES ${PROJECT_SOURCE_DIR}/tests/link)
hydro_fuzz_target(app_config      app/config_fuzz.cpp             LIBS hydro::app)
hydro_fuzz_target(app_request     app/request_fuzz.cpp            LIBS hydro::app)
hydro_fuzz_target(telemetry_mqtt  telemetry/mqtt_command_fuzz.cpp LIBS hydro::app)
hydro_fuzz_target(telemetry_blynk telemetry/blynk_command_fuzz.cpp LIBS hydro::app)
hydro_fuzz_target(core_state      core/state_fuzz.cpp             LIBS hydro::core hydro::app)
hydro_fuzz_target(history_time    history/time_fuzz.cpp           LIBS hydro::history hydro::cli)
hydro_fuzz_target(hydroctl_history hydroctl/history_args_fuzz.cpp LIBS hydro::cli)
