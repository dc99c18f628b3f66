#!/bin/bash
# `scripts/mutate.sh --check` (ctest: repo.mutations_apply) catches a record
# that no longer fits the tree: each case below spoils one field of a copy of
# the first record of scripts/mutations.txt, and the check must fail, naming
# each spoilt copy and its problem. The unspoilt record must pass, so that a
# failure is the spoilt field's doing.
# Usage: mutations_check_test.sh SOURCE_DIR
set -euo pipefail
src=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# The first record: from its name: line to the blank line after it.
awk '/^name:/ { on = 1 } on && /^$/ { exit } on' "$src/scripts/mutations.txt" >"$tmp/good.txt"
name=$(sed -n 's/^name: *//p' "$tmp/good.txt")
from=$(sed -n 's/^from: *//p' "$tmp/good.txt")
if [ -z "$name" ] || [ -z "$from" ]; then
  echo "FAIL: no first record with a name and a from in $src/scripts/mutations.txt"
  exit 1
fi

check() {  # LIST -> the check's output; its status in $status
  status=0
  out=$(HYDRO_MUTATE_LIST=$1 "$src/scripts/mutate.sh" --check 2>&1) || status=$?
}

check "$tmp/good.txt"
if [ "$status" -ne 0 ]; then
  echo "FAIL: the unspoilt record '$name' does not pass:"
  printf '%s\n' "$out"
  exit 1
fi

# One spoilt copy of the record per case, each under the case's name, all
# in one list (one run of the check: python starts once).
# case | sed script spoiling the record | what the check must say about it
cases=(
  "from-gone|s/^from: .*/from:  no such text in the file/|occurs 0 times"
  "from-twice|s/^from: .*/from:  ;/|times in"
  "to-changes-nothing|/^from:/h; /^to:/{g; s/^from:/to:/; }|changes nothing"
  "file-gone|s/^file: .*/file:  daemon\/no_such_file.cpp/|cannot read"
  "tests-target-gone|s/^tests: .*/tests: test_no_such_target/|is no add_executable"
  "expect-gone|s/^expect: .*/expect: Cycle.NoSuchTest/|is no TEST"
  "expect-not-suite-dot-name|s/^expect: .*/expect: NoSuchSuite/|is no TEST"
)
failed=0
: >"$tmp/spoilt.txt"
for c in "${cases[@]}"; do
  IFS='|' read -r what script says <<<"$c"
  sed "$script" "$tmp/good.txt" >"$tmp/one.txt"
  if cmp -s "$tmp/good.txt" "$tmp/one.txt"; then
    echo "FAIL ($what): the sed script left the record unchanged"
    failed=1
  fi
  sed "s/^name: .*/name:  $what/" "$tmp/one.txt" >>"$tmp/spoilt.txt"
  echo >>"$tmp/spoilt.txt"
done
check "$tmp/spoilt.txt"
if [ "$status" -eq 0 ]; then
  echo "FAIL: the check passed a list of spoilt records:"
  printf '%s\n' "$out"
  failed=1
fi
for c in "${cases[@]}"; do
  IFS='|' read -r what script says <<<"$c"
  if grep -q "^STALE $what .*$says" <<<"$out"; then
    echo "ok: $(grep -m 1 "^STALE $what " <<<"$out")"
  else
    echo "FAIL ($what): no 'STALE $what ... $says' in the check's output"
    failed=1
  fi
done
[ "$failed" -eq 0 ] || printf '%s\n' "$out"
exit "$failed"
