#!/usr/bin/env bash
# Installs what is missing, builds everything (warnings are errors), runs every
# test, then fuzzes each libFuzzer target briefly under ASan + UBSan on its
# committed corpus (docs/fuzzing.md). A finding fails the run.
#   FUZZ_CI_SECONDS=N   seconds per fuzz target (default 20; 0 skips fuzzing)
set -euo pipefail
cd "$(dirname "$0")/.."
fuzz_seconds=${FUZZ_CI_SECONDS:-20}
[[ $fuzz_seconds =~ ^[0-9]+$ ]] || { echo "test.sh: FUZZ_CI_SECONDS must be a number" >&2; exit 2; }
if ((fuzz_seconds > 0)); then ./scripts/install-deps.sh --fuzz; else ./scripts/install-deps.sh; fi
cmake --preset ci
cmake --build --preset ci
if ((fuzz_seconds > 0)); then
  # The fuzz targets' sanitizer build (clang, build/fuzz) needs no test's
  # result, so it runs beside ctest at the lowest priority: the real-time
  # tests (mega-sim, hydrod, mosquitto) leave most of a core idle, and a
  # nice 19 build takes only what they leave.
  mkdir -p build
  # Its own process group, so a failing ctest stops the whole build with it.
  setsid -w nice -n 19 ./scripts/fuzz.sh --build-only >build/fuzz-build.log 2>&1 &
  fuzz_build=$!
  trap 'kill -- "-$fuzz_build" 2>/dev/null || true' EXIT
fi
ctest --preset ci
if ((fuzz_seconds > 0)); then
  wait "$fuzz_build" || { cat build/fuzz-build.log; echo "test.sh: the fuzz build failed" >&2; exit 1; }
  trap - EXIT
  # Runs every fuzz target, two at a time.
  FUZZ_CI_SECONDS=$fuzz_seconds ./scripts/fuzz.sh --ci --no-build
fi
