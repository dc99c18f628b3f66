# Unit tests of a cross build (cmake/toolchains/, scripts/cross-test.sh) run
# under qemu-user-static. Test discovery moves from the build to ctest (the
# build then never runs the emulator), and the 5 s discovery timeout, which a
# test program listing its tests under qemu on a loaded machine exceeds,
# becomes 120 s. A directory's own DISCOVERY_TIMEOUT still wins (it comes last).
set(CMAKE_GTEST_DISCOVER_TESTS_DISCOVERY_MODE PRE_TEST)
function(gtest_discover_tests target)
  _gtest_discover_tests(${target} DISCOVERY_TIMEOUT 120 ${ARGN})
endfunction()
