#!/usr/bin/env bash
# Builds the Debian packages into dist/ (docs/packaging.md):
#   scripts/package.sh [amd64|arm64|armhf|all]     (default: this machine's)
# The native build makes hydroctl, hydroctl-firmware (Architecture: all) and
# hydroctl-sim; a cross build (cmake/toolchains/) makes hydroctl and, when
# ARCH's simavr is installable, hydroctl-sim. Depends come from dpkg-shlibdeps.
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

for arch in "${archs[@]}"; do
  build=build/pkg-$arch
  args=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_INSTALL_PREFIX=/usr -DHYDRO_BUILD_TESTS=OFF
        -DHYDRO_COMPONENTS="common;fis;protocol;firmware;sim;core;link;history;telemetry;app;cli")
  if [[ $arch != "$host" ]]; then
    ./scripts/install-deps.sh --cross "$arch"
    case $arch in arm64) triplet=aarch64-linux-gnu ;; armhf) triplet=arm-linux-gnueabihf ;; esac
    args+=(-DCMAKE_TOOLCHAIN_FILE=cmake/toolchains/$triplet.cmake)
    # hydroctl-sim needs ARCH's simavr; without it the package is left out.
    if ! ./scripts/install-deps.sh --cross-sim "$arch"; then
      echo "package: no simavr for $arch, building hydroctl only"
      args+=(-DHYDRO_COMPONENTS="common;fis;protocol;firmware;core;link;history;telemetry;app;cli")
    fi
  fi
  # Debian's hardening flags for ARCH (and DEB_HOST_* for dpkg-shlibdeps,
  # which then reads ARCH's libraries with ARCH's objdump).
  eval "$(dpkg-architecture -a "$arch" -s 2> /dev/null)"
  eval "$(DEB_BUILD_MAINT_OPTIONS=hardening=+all dpkg-buildflags --export=sh)"
  echo "package: $arch in $build"
  cmake -S . -B "$build" "${args[@]}" "${launcher[@]}" > "$build.configure.log" 2>&1 ||
    { cat "$build.configure.log"; exit 1; }
  cmake --build "$build" -j2
  (cd "$build" && cpack -G DEB > cpack.log 2>&1) || { cat "$build/cpack.log"; exit 1; }
  cp "$build"/dist/*.deb dist/
  unset CFLAGS CXXFLAGS CPPFLAGS LDFLAGS
done

echo "package: lintian"
status=0
for deb in dist/*.deb; do
  lintian --fail-on error --tag-display-limit 0 "$deb" || status=1
done
ls -l dist/*.deb
exit $status
