#!/usr/bin/env bash
# scripts/demo.sh in its non-interactive mode: it must run the simulated rack,
# dose (the reservoir starts at pH 4.5, TDS 300 ppm), print the final status
# and the history, exit 0, and leave no process or temp dir behind.
set -euo pipefail
build=$1 source=$2
fail() { echo "FAIL: $*"; exit 1; }
# Without DEMO_BUILD_DIR the demo builds only its own targets: each must be a
# target of this build (a renamed one would break a fresh clone's demo).
targets=$("$source/scripts/demo.sh" --targets)
help=$(cmake --build "$build" --target help)
for t in $targets; do
  grep -qE "^(\.\.\. )?$t(:| |$)" <<<"$help" || fail "demo target $t is not a target of $build"
done
[[ -n $targets ]] || fail "demo.sh --targets printed nothing"
out=$(DEMO_SECONDS=${DEMO_TEST_SECONDS:-30} DEMO_BUILD_DIR=$build "$source/scripts/demo.sh" 2>&1) \
  || { echo "$out"; echo "demo.sh failed"; exit 1; }
echo "$out"
grep -q "^=== status after" <<<"$out" || fail "no final status"
grep -q "^=== history" <<<"$out" || fail "no history summary"
grep -qi "ph_up" <<<"${out#*=== history}" || fail "no pH Up dose in the history"
dir=$(sed -n 's|.*(logs: \(.*\)/hydrod.log).*|\1|p' <<<"$out")
[[ -n $dir ]] || fail "demo did not print its dir"
[[ ! -e $dir ]] || fail "demo left $dir behind"
if pgrep -f -- "$dir" >/dev/null; then fail "demo left processes running in $dir"; fi
echo "demo: ok"
