# Cross build for Debian arm64 (64-bit Raspberry Pi OS, Pi 3/4/5):
#   ./scripts/install-deps.sh --cross arm64
#   cmake -S . -B build/arm64 -DCMAKE_TOOLCHAIN_FILE=cmake/toolchains/aarch64-linux-gnu.cmake
# scripts/package.sh and scripts/cross-test.sh use it.
set(triplet aarch64-linux-gnu)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(HYDRO_DEB_ARCH arm64)  # the packages' Architecture (cmake/packaging.cmake)
set(qemu qemu-aarch64-static)
include(${CMAKE_CURRENT_LIST_DIR}/debian-multiarch.cmake)
