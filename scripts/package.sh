#!/usr/bin/env bash
# Builds the Debian packages into dist/ (docs/packaging.md):
#   scripts/package.sh [amd64|arm64|armhf|all]     (default: this machine's)
# Each build makes hydroctl, hydroctl-firmware (Architecture: all, the same
# from every build) and hydroctl-sim (a cross build only when ARCH's simavr is
# installable). The native build is build/pkg-ARCH (Debian's hardening
# flags); a cross build is scripts/cross-test.sh's build/cross-ARCH
# (cmake/toolchains/). Depends come from dpkg-shlibdeps.
# Installs what it needs itself (install-deps.sh --package / --cross ARCH),
# then runs lintian on every package: any error fails, warnings are listed.
set -euo pipefail
cd "$(dirname "$0")/.."

host=$(dpkg --print-architecture)
case ${1:-$host} in
  all) archs=(amd64 arm64 armhf) ;;
  amd64 | arm64 | armhf) archs=("${1:-$host}") ;;
  *) echo "usage: scripts/package.sh [amd64|arm64|armhf|all]" >&2; exit 2 ;;
esac

./scripts/install-deps.sh --package
# Reproducible: the changelog date and the archive times are the last commit's.
SOURCE_DATE_EPOCH=$(git log -1 --format=%ct 2> /dev/null || date +%s)
export SOURCE_DATE_EPOCH
launcher=()
command -v ccache > /dev/null && launcher=(-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
mkdir -p dist

source scripts/packaging/cross.sh
for arch in "${archs[@]}"; do
  echo "package: $arch"
  targets=(hydrod hydroctl hydro_man hydro_changelogs)
  if [[ $arch == "$host" ]]; then
    # Debian's hardening flags (the cross builds get the compiler's defaults:
    # PIE, and the linker's relro).
    build=build/pkg-$arch
    eval "$(DEB_BUILD_MAINT_OPTIONS=hardening=+all dpkg-buildflags --export=sh)"
    mkdir -p build
    # Given on every configure (the environment would count only at the
    # first); CMake has no CPPFLAGS, so -D_FORTIFY_SOURCE=2 joins the others.
    cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_INSTALL_PREFIX=/usr \
          -DCMAKE_C_FLAGS="$CPPFLAGS $CFLAGS" -DCMAKE_CXX_FLAGS="$CPPFLAGS $CXXFLAGS" \
          -DCMAKE_EXE_LINKER_FLAGS="$LDFLAGS" \
          -DHYDRO_BUILD_TESTS=OFF -DHYDRO_COMPONENTS="common;fis;protocol;firmware;sim;core;alerts;config;link;history;telemetry;app;cli" \
          "${launcher[@]}" > "$build.configure.log" 2>&1 || { cat "$build.configure.log"; exit 1; }
    unset CFLAGS CXXFLAGS CPPFLAGS LDFLAGS
    targets+=(mega-sim hydro_firmware)
  elif ./scripts/install-deps.sh --cross-sim "$arch"; then
    # The unit tests' build (scripts/cross-test.sh), plus the firmware and mega-sim.
    build=$(cross_configure "$arch" -DHYDRO_BUILD_FIRMWARE=ON \
              -DHYDRO_COMPONENTS="common;fis;protocol;firmware;sim;core;alerts;config;link;history;telemetry;app;cli")
    targets+=(mega-sim hydro_firmware)
  else
    echo "package: no simavr for $arch: hydroctl only"
    build=$(cross_configure "$arch" -DHYDRO_BUILD_FIRMWARE=OFF \
              -DHYDRO_COMPONENTS="common;fis;protocol;firmware;core;alerts;config;link;history;telemetry;app;cli")
  fi
  cmake --build "$build" -j2 --target "${targets[@]}"
  # dpkg-shlibdeps reads ARCH's libraries with ARCH's objdump (DEB_HOST_*).
  (eval "$(dpkg-architecture -a "$arch" -s 2> /dev/null)" && cd "$build" && rm -rf dist &&
     cpack -G DEB > cpack.log 2>&1) || { cat "$build/cpack.log"; exit 1; }
  for deb in "$build"/dist/*.deb; do
    # A cross build's packages once came out as this machine's (CPack asks dpkg).
    a=$(dpkg-deb -f "$deb" Architecture)
    [[ $a == "$arch" || $a == all ]] || { echo "package: $deb is Architecture $a, not $arch" >&2; exit 1; }
  done
  cp "$build"/dist/*.deb dist/
done

echo "package: lintian"
status=0
for deb in dist/*.deb; do
  lintian --fail-on error --tag-display-limit 0 "$deb" || status=1
done
ls -l dist/*.deb
exit $status
