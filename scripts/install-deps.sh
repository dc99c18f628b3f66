#!/usr/bin/env bash
# Installs, with apt-get, whatever this project needs that the machine lacks.
# Idempotent: a second run installs nothing and takes about a second.
#   (no option)     everything: daemon, CLI, firmware, simulator, tests, broker
#   --gateway       only what building hydrod and hydroctl needs (a Raspberry Pi
#                   building from source: no AVR toolchain, simulator, tests or
#                   broker; `cmake --preset gateway`)
#   --fuzz          everything, plus what scripts/fuzz.sh needs (clang, its
#                   sanitizer runtimes, libFuzzer), which CI does not
#   --package       everything, plus what scripts/package.sh needs (lintian)
#   --cross ARCH    the cross toolchain and ARCH's (arm64, armhf) -dev packages
#                   of the daemon, CLI and unit tests, plus qemu-user-static
#                   (scripts/package.sh, scripts/cross-test.sh); adds ARCH to dpkg
#   --cross-sim ARCH  ARCH's simavr, for a cross-built hydroctl-sim
set -euo pipefail

# The daemon and CLI: what `cmake --preset gateway` needs (and, with an
# architecture suffix, a cross build). scdoc builds the man pages.
GATEWAY_LIBS=(
  libboost-dev libboost-system-dev
  libspdlog-dev libfmt-dev
  libserialport-dev
  libpaho-mqttpp-dev libpaho-mqtt-dev libssl-dev  # libssl: MQTT TLS, and SHA-256 for backups
  libsqlite3-dev
  libsystemd-dev
  libcurl4-openssl-dev  # alerts: ntfy, webhook and e-mail delivery
)
GATEWAY_TOOLS=(build-essential cmake pkg-config git nlohmann-json3-dev scdoc)

PKGS=()
case ${1:-} in
  --gateway)
    PKGS=("${GATEWAY_TOOLS[@]}" "${GATEWAY_LIBS[@]}")
    ;;
  --cross)
    arch=${2:?usage: install-deps.sh --cross arm64|armhf}
    case $arch in arm64 | armhf) ;; *) echo "install-deps: unknown architecture '$arch'" >&2; exit 2 ;; esac
    PKGS=("${GATEWAY_TOOLS[@]}" "crossbuild-essential-$arch" qemu-user-static dpkg-dev fakeroot)
    # and the unit tests (tests/fis and tests/bench configure with fuzzylite and benchmark)
    for p in "${GATEWAY_LIBS[@]}" libgtest-dev libgmock-dev libfuzzylite-dev libbenchmark-dev; do PKGS+=("$p:$arch"); done
    ;;
  --cross-sim)
    arch=${2:?usage: install-deps.sh --cross-sim arm64|armhf}
    PKGS=("libsimavr-dev:$arch" "libelf-dev:$arch")
    ;;
  "" | --fuzz | --package)
    PKGS=("${GATEWAY_TOOLS[@]}" "${GATEWAY_LIBS[@]}"
      sqlite3 systemd
      # simulation: the real firmware in simavr
      gcc-avr avr-libc binutils-avr arduino-core-avr
      simavr libsimavr-dev libelf-dev
      # tests and benchmarks
      libgtest-dev libgmock-dev libbenchmark-dev libfuzzylite-dev
      fuzzylite  # its CLI: tests/bench/batch_vs_fuzzylite.sh
      mosquitto mosquitto-clients openssl
      python3-aiosmtpd  # tests/alerts: a real SMTP receiver
      python3-jinja2  # tests/telemetry: Home Assistant's templates rendered as HA does
      librsvg2-bin
      groff-base  # tests/packaging checks the man pages
    )
    [[ ${1:-} == --fuzz ]] && PKGS+=(clang-14 libclang-rt-14-dev libfuzzer-14-dev llvm-14)
    [[ ${1:-} == --package ]] && PKGS+=(dpkg-dev fakeroot lintian)
    ;;
  *)
    echo "usage: install-deps.sh [--gateway | --fuzz | --package | --cross[-sim] arm64|armhf]" >&2
    exit 2
    ;;
esac

SUDO=""; [[ $(id -u) -ne 0 ]] && SUDO=sudo
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if ((${#missing[@]})); then
  echo "install-deps: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  if [[ ${1:-} == --cross* ]] && ! dpkg --print-foreign-architectures | grep -qx "$2"; then
    $SUDO dpkg --add-architecture "$2"
  fi
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
