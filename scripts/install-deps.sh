#!/usr/bin/env bash
# Installs, with apt-get, whatever this project needs that the machine lacks.
# Idempotent: a second run installs nothing and takes about a second.
# --fuzz also installs what scripts/fuzz.sh needs (clang, its sanitizer
# runtimes, libFuzzer), which the normal build and CI do not.
set -euo pipefail

PKGS=(
  build-essential cmake pkg-config git
  libboost-dev libboost-system-dev
  libspdlog-dev libfmt-dev nlohmann-json3-dev
  libserialport-dev
  libpaho-mqttpp-dev libpaho-mqtt-dev libssl-dev
  libsqlite3-dev sqlite3
  libsystemd-dev systemd
  # simulation: the real firmware in simavr
  gcc-avr avr-libc binutils-avr arduino-core-avr
  simavr libsimavr-dev libelf-dev
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev libfuzzylite-dev
  mosquitto mosquitto-clients openssl
  librsvg2-bin
)
if [[ ${1:-} == --fuzz ]]; then
  PKGS+=(clang-14 libclang-rt-14-dev libfuzzer-14-dev llvm-14)
fi

missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if ((${#missing[@]})); then
  echo "install-deps: installing ${missing[*]}"
  SUDO=""; [[ $(id -u) -ne 0 ]] && SUDO=sudo
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
