# Shared part of the cross toolchain files: Debian 12's crossbuild-essential
# compiler for `triplet` and the multiarch -dev packages
# (./scripts/install-deps.sh --cross ARCH). In: triplet, CMAKE_SYSTEM_PROCESSOR,
# qemu (the qemu-user-static binary that runs the tests), HYDRO_DEB_ARCH.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_C_COMPILER ${triplet}-gcc)
set(CMAKE_CXX_COMPILER ${triplet}-g++)
# Debian's multiarch layout: libraries and CMake packages in /usr/lib/${triplet},
# headers in /usr/include (the cross compiler adds /usr/include/${triplet}).
# Programs (scdoc, gzip, avr-gcc) stay the host's.
set(CMAKE_LIBRARY_ARCHITECTURE ${triplet})
set(ENV{PKG_CONFIG_LIBDIR} /usr/lib/${triplet}/pkgconfig:/usr/share/pkgconfig)
set(ENV{PKG_CONFIG_PATH} "")
# GCC's note that the ABI of passing some pairs changed in GCC 10.1 (arm64,
# armhf) concerns code built by older compilers, of which there is none.
set(CMAKE_CXX_FLAGS_INIT -Wno-psabi)
# Tests (ctest, gtest_discover_tests) run under qemu-user-static.
# LeakSanitizer (tests/protocol's sanitized build) cannot run under qemu-user
# (it stops the process with ptrace); address and UB checks stay on.
set(CMAKE_CROSSCOMPILING_EMULATOR env;ASAN_OPTIONS=detect_leaks=0;/usr/bin/${qemu};-L;/usr/${triplet})
