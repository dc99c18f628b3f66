#!/bin/sh
# Fails when fewer tests are registered than tests/test-floor.txt says. A test
# binary whose test list was not generated, a test directory no longer added,
# a component whose tests went missing: each lowers the count, and without
# this check ctest would still report 100 % passed over what is left.
# Usage: check_test_floor.sh CTEST BUILD_DIR FLOOR_FILE [PARTIAL_BUILD_REASON]
set -eu
ctest=$1
build_dir=$2
floor_file=$3
partial=${4:-}

if [ -n "$partial" ]; then
  # An explicit opt-out (-DHYDRO_BUILD_FIRMWARE=OFF, a HYDRO_COMPONENTS subset)
  # registers fewer tests on purpose; ctest lists this check as skipped.
  echo "SKIPPED: partial build ($partial); the floor counts the full build"
  exit 77
fi
floor=$(grep -v '^[[:space:]]*#' "$floor_file" | tr -d '[:space:]')
case $floor in
  '' | *[!0-9]*) echo "FAIL: $floor_file holds no test count"; exit 1 ;;
esac
listing=$("$ctest" --test-dir "$build_dir" -N)
count=$(printf '%s\n' "$listing" | sed -n 's/^Total Tests: *//p')
if [ -z "$count" ]; then
  echo "FAIL: no 'Total Tests' in the output of ctest -N:"
  printf '%s\n' "$listing"
  exit 1
fi
# gtest_discover_tests registers a placeholder for a binary it could not list.
placeholders=$(printf '%s\n' "$listing" | grep -E 'Test +#[0-9]+: .*_NOT_BUILT' || true)
not_built=$(printf '%s' "$placeholders" | grep -c . || true)
if [ "$count" -lt "$floor" ] || [ "$not_built" -gt 0 ]; then
  echo "FAIL: $count tests registered ($not_built placeholders of test binaries not built or not listed), the floor is $floor ($floor_file)."
  echo "Tests went missing from this build: find out which before trusting a green run."
  [ -z "$placeholders" ] || printf '%s\n' "$placeholders"
  exit 1
fi
echo "OK: $count tests registered, floor $floor"
if [ "$count" -gt "$floor" ]; then
  echo "(raise the floor in $floor_file to $count when these tests are meant to stay)"
fi
