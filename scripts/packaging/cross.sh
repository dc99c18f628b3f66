# Sourced by scripts/cross-test.sh and scripts/package.sh: one cross build
# directory per architecture, build/cross-ARCH, configured the same way by
# both, so the libraries the unit tests need are compiled once and the
# package comes out of the build that was tested.

# cross_triplet ARCH: the GNU triplet of a Debian architecture we cross-build for.
cross_triplet() {
  case $1 in
    arm64) echo aarch64-linux-gnu ;;
    armhf) echo arm-linux-gnueabihf ;;
    *) echo "unknown architecture '$1' (arm64 or armhf)" >&2; return 2 ;;
  esac
}

# cross_configure ARCH [extra cmake arguments]: installs ARCH's toolchain and
# -dev packages, configures build/cross-ARCH (prefix /usr, warnings as
# errors, `install` does not build every test first), and prints its path.
cross_configure() {
  local arch=$1 triplet build
  shift
  triplet=$(cross_triplet "$arch")
  ./scripts/install-deps.sh --cross "$arch" >&2
  build=build/cross-$arch
  mkdir -p build
  local launcher=()
  command -v ccache > /dev/null && launcher=(-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
  cmake -S . -B "$build" -DCMAKE_TOOLCHAIN_FILE=cmake/toolchains/$triplet.cmake \
        -DCMAKE_BUILD_TYPE=RelWithDebInfo -DHYDRO_WERROR=ON -DCMAKE_INSTALL_PREFIX=/usr \
        -DCMAKE_SKIP_INSTALL_ALL_DEPENDENCY=ON "${launcher[@]}" "$@" > "$build.configure.log" 2>&1 ||
    { cat "$build.configure.log" >&2; return 1; }
  echo "$build"
}
