#!/bin/sh
# The needs_threads label of one test program is exact (cmake/needs-threads.cmake):
#   check_label.sh PROGRAM SHIM [PATTERN...]     (gtest names, * for a fixture's tests)
# With SHIM preloaded (a thread or a process is exit 99): every test not named
# passes, and every named test exists and does start a thread or a process.
set -u
program=$1 shim=$2
shift 2
[ -f "$shim" ] || { echo "FAIL: no $shim"; exit 1; }
threaded=$(printf '%s:' "$@")
# ASan (test_protocol, test_firmware) wants to be first in the library list.
export ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}verify_asan_link_order=0"
log=$(mktemp)
trap 'rm -f "$log"' EXIT
LD_PRELOAD=$shim "$program" --gtest_brief=1 --gtest_filter="-${threaded%:}" > "$log" 2>&1
rc=$?
if [ $rc -ne 0 ]; then
  tail -n 20 "$log"
  if grep -q '^needs_threads: ' "$log"; then
    echo "FAIL: $(grep '^\[ RUN' "$log" | tail -n 1 | sed 's/^\[ RUN *\] //') starts a thread or a process: label it NEEDS_THREADS"
  else
    echo "FAIL: $program without threads exited $rc"
  fi
  exit 1
fi
n=0
for pattern in "$@"; do
  # "Suite." then "  Test" lines
  tests=$("$program" --gtest_list_tests --gtest_filter="$pattern" |
          awk '/^[^ ]/ { suite = $1 } /^  / { print suite $1 }')
  [ -n "$tests" ] || { echo "FAIL: NEEDS_THREADS $pattern matches no test"; exit 1; }
  for t in $tests; do
    LD_PRELOAD=$shim "$program" --gtest_filter="$t" > "$log" 2>&1
    rc=$?
    if [ $rc -ne 99 ]; then
      tail -n 5 "$log"
      echo "FAIL: $t is labelled needs_threads but ran without a thread or a process (exit $rc)"
      exit 1
    fi
    echo "$t: $(grep '^needs_threads: ' "$log")"
    n=$((n + 1))
  done
done
echo "ok: $(basename "$program"): $n tests need threads, the others pass without"
