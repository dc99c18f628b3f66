#!/usr/bin/env bash
# The chaos test, longer than ctest runs it: hydrod on mega-sim with its
# broker, hit by random kill -9s (also mid-PULSE), Mega resets, pulled links
# and broker restarts, checking every invariant after each round
# (tests/telemetry/chaos_test.cpp). Repeat a run with the same seed.
#
#   scripts/chaos.sh [ROUNDS] [SEED] [BUILD_DIR]     defaults: 40 1 build/ci
#   HYDRO_CHAOS_FAULTS=stall,history_locked  only these faults (of kill9,
#   kill9_mid_pulse, mega_reset, link_pulled, stall, history_locked,
#   broker_restart)
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-40} seed=${2:-1} build=${3:-build/ci}
bin=$build/tests/telemetry/test_telemetry_chaos
[[ -x $bin ]] || { echo "chaos: $bin is missing; build first (cmake --build --preset ci)" >&2; exit 1; }
HYDRO_CHAOS_ROUNDS=$rounds HYDRO_CHAOS_SEED=$seed exec "$bin"
