# Cross build for Debian armhf (32-bit Raspberry Pi OS, ARMv7 and later):
#   ./scripts/install-deps.sh --cross armhf
#   cmake -S . -B build/armhf -DCMAKE_TOOLCHAIN_FILE=cmake/toolchains/arm-linux-gnueabihf.cmake
# scripts/package.sh and scripts/cross-test.sh use it.
set(triplet arm-linux-gnueabihf)
set(CMAKE_SYSTEM_PROCESSOR arm)
set(HYDRO_DEB_ARCH armhf)  # the packages' Architecture (cmake/packaging.cmake)
set(qemu qemu-arm-static)
include(${CMAKE_CURRENT_LIST_DIR}/debian-multiarch.cmake)
