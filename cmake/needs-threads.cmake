# The unit tests that start a thread or fork carry the ctest label
# needs_threads. qemu-user 7.2 (Debian 12's) cannot run them: a thread or a
# fork hangs under qemu-aarch64-static and crashes under qemu-arm-static, so
# scripts/cross-test.sh leaves them out (ctest -LE needs_threads) and says
# why. Natively they run as every other test does.
#
#   hydro_discover_tests(TARGET [NEEDS_THREADS Suite.Test...] [gtest_discover_tests options])
#
# is gtest_discover_tests with the named tests labelled. A native build also
# checks that the label is exact (TARGET.needs_threads_label,
# tests/needs_threads/): every other test of TARGET passes with
# pthread_create, fork, vfork, system, popen and posix_spawn made fatal, and
# every named test does call one of them.
function(hydro_discover_tests target)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "NEEDS_THREADS")
  if(arg_NEEDS_THREADS)
    list(JOIN arg_NEEDS_THREADS ":" threaded)
    gtest_discover_tests(${target} TEST_FILTER "-${threaded}" ${arg_UNPARSED_ARGUMENTS})
    gtest_discover_tests(${target} TEST_FILTER "${threaded}" ${arg_UNPARSED_ARGUMENTS}
                         PROPERTIES LABELS needs_threads)
  else()
    gtest_discover_tests(${target} ${arg_UNPARSED_ARGUMENTS})
  endif()
  if(NOT CMAKE_CROSSCOMPILING)
    if(NOT TARGET hydro_no_threads)
      add_library(hydro_no_threads MODULE ${PROJECT_SOURCE_DIR}/tests/needs_threads/no_threads.c)
      # C: hydro_warnings' list has C++-only flags.
      target_compile_options(hydro_no_threads PRIVATE -Wall -Wextra -Wpedantic -Wconversion
                                                      $<$<BOOL:${HYDRO_WERROR}>:-Werror>)
    endif()
    add_dependencies(${target} hydro_no_threads)
    add_test(NAME ${target}.needs_threads_label
             COMMAND ${PROJECT_SOURCE_DIR}/tests/needs_threads/check_label.sh
                     $<TARGET_FILE:${target}> $<TARGET_FILE:hydro_no_threads> ${arg_NEEDS_THREADS})
  endif()
endfunction()
