#!/usr/bin/env bash
# Mutation testing of the safety rules: applies each mutation listed in
# scripts/mutations.txt, one at a time, to a scratch copy of the tree (never
# this tree), builds only the test executables the mutation names, runs them
# and prints which mutations the tests kill and which survive. Exits non-zero
# if any mutation survives, fails to apply or fails to build, or is caught but
# not by the test its record names in `expect`. A static_assert in a test
# source that stops the mutant from compiling counts as a kill.
#
#   scripts/mutate.sh                 every mutation
#   scripts/mutate.sh 'fw-|clock'     those whose name matches the regex
#   scripts/mutate.sh --check [REGEX] no build, seconds (ctest: repo.mutations_apply):
#                                     every record still applies to this tree
#
# --check fails when a record's file is gone, its `from` text does not occur
# exactly once or equals `to`, a `tests` target is no test executable, or its
# `expect` is no TEST/TEST_F in tests/: a refactor that moves a guarded rule
# then fails CI until the record follows it. $HYDRO_MUTATE_LIST names another
# list (default scripts/mutations.txt; its file paths are still from the root).
#
# The scratch copy lives in $HYDRO_MUTATE_DIR (default
# /tmp/hydroctl-mutate-<uid>) and is kept between runs: the same paths make
# every unchanged object a ccache hit, and only the mutated file's dependants
# rebuild. The firmware toolchain is not needed (host test binaries only).
# Lists of targets are word-split on purpose.
# shellcheck disable=SC2086
set -euo pipefail

repo=$(cd "$(dirname "$0")/.." && pwd)
list=${HYDRO_MUTATE_LIST:-$repo/scripts/mutations.txt}
check_only=false
if [ "${1:-}" = --check ]; then check_only=true; shift; fi
filter=${1:-}
scratch=${HYDRO_MUTATE_DIR:-/tmp/hydroctl-mutate-$(id -u)}
src="$scratch/src"
build="$scratch/build"
logs="$scratch/logs"
jobs=${HYDRO_MUTATE_JOBS:-2}
test_timeout_s=${HYDRO_MUTATE_TEST_TIMEOUT_S:-900}

case "$scratch" in
  "$repo" | "$repo"/*) echo "mutate.sh: the scratch dir must be outside the tree" >&2; exit 2 ;;
esac

# ---- the mutation list: name, rule, file, tests, from, to per record
names=() rules=() files=() tests=() froms=() tos=() expects=()
parse_list() {
  local line key value n=-1
  while IFS= read -r line || [ -n "$line" ]; do
    case "$line" in '#'* | '') continue ;; esac
    key=${line%%:*}
    value=${line#*:}
    value=${value#"${value%%[![:space:]]*}"}  # strip the padding after "key:"
    case "$key" in
      name) n=$((n + 1)); names[n]=$value; rules[n]=''; files[n]=''; tests[n]=''; froms[n]=''; tos[n]=''; expects[n]='' ;;
      rule) rules[n]=$value ;;
      file) files[n]=$value ;;
      tests) tests[n]=$value ;;
      from) froms[n]=$value ;;
      to) tos[n]=$value ;;
      expect) expects[n]=$value ;;
      *) echo "mutate.sh: $list: unknown key '$key' in: $line" >&2; exit 2 ;;
    esac
  done <"$list"
  local i
  for i in "${!names[@]}"; do
    if [ -z "${files[i]}" ] || [ -z "${tests[i]}" ] || [ -z "${froms[i]}" ]; then
      echo "mutate.sh: $list: record '${names[i]}' needs file, tests and from" >&2
      exit 2
    fi
  done
}

# Replaces the one occurrence of FROM by TO in FILE ("\n" = line break).
# Exit 3 when FILE cannot be read, FROM does not occur exactly once or TO is
# the same text. With --dry-run first, changes nothing and takes any number of
# FILE FROM TO triples (one python start for the whole list: --check is quick);
# its messages then start with the triple's number from 0 and a colon.
apply_mutation() {
  python3 - "$@" <<'EOF'
import sys
args = sys.argv[1:]
dry = args[:1] == ["--dry-run"]
args = args[1:] if dry else args
status = 0
for k in range(0, len(args) - 2, 3):
    path, old, new = args[k], args[k + 1].replace("\\n", "\n"), args[k + 2].replace("\\n", "\n")
    where = f"{k // 3}: " if dry else ""
    try:
        text = open(path, encoding="utf-8").read()
    except OSError as e:
        print(f"{where}cannot read {path}: {e.strerror}", file=sys.stderr)
        status = 3
        continue
    n = text.count(old)
    if n != 1:
        print(f"{where}'{args[k + 1]}' occurs {n} times in {path}", file=sys.stderr)
        status = 3
    elif old == new:
        print(f"{where}'to' is the same text as 'from': the mutation changes nothing", file=sys.stderr)
        status = 3
    elif not dry:
        open(path, "w", encoding="utf-8").write(text.replace(old, new))
sys.exit(status)
EOF
}

# --check of record I (its apply problems given): prints what no longer fits
# the tree, a line a problem.
check_record() {
  local i=$1 t suite case_name
  [ -z "${2:-}" ] || printf '%s\n' "$2"
  for t in ${tests[i]}; do
    # add_executable, or a tests/ helper that wraps it (hydro_*_test(NAME ...)).
    grep -rqzE --include=CMakeLists.txt "(add_executable|hydro_[a-z_]+_test)\([[:space:]]*${t}[[:space:]]" "$repo/tests" ||
      echo "tests: '$t' is no add_executable in tests/"
  done
  [ -n "${expects[i]}" ] || return 0
  suite=${expects[i]%%.*} case_name=${expects[i]#*.}
  if ! [[ ${expects[i]} =~ ^[A-Za-z0-9_]+\.[A-Za-z0-9_]+$ ]] ||
     ! grep -rqzE --include='*.cpp' \
       "TEST(_F)?\([[:space:]]*${suite}[[:space:]]*,[[:space:]]*${case_name}[[:space:]]*\)" "$repo/tests"; then
    echo "expect: '${expects[i]}' is no TEST(Suite, Name) or TEST_F in tests/"
  fi
}

copy_tree() {
  rm -rf "$src"
  mkdir -p "$src" "$logs"
  # What git would commit, including uncommitted edits; never build dirs.
  (cd "$repo" && git ls-files -z --cached --others --exclude-standard |
     tar --null --ignore-failed-read -cf - -T - 2>/dev/null) | tar -xf - -C "$src"
}

binary_of() {
  find "$build/tests" -type f -name "$1" -perm -u+x | head -n 1
}

# Runs the test executables; prints the first failing tests. Status 0 = all pass.
run_tests() {
  local log=$1 t bin status=0
  shift
  : >"$log"
  for t in "$@"; do
    bin=$(binary_of "$t")
    if [ -z "$bin" ]; then echo "no executable $t" >>"$log"; return 2; fi
    # A mutant that hangs counts as detected when the timeout ends it.
    if ! (cd "$(dirname "$bin")" && timeout "$test_timeout_s" "$bin" --gtest_brief=1) >>"$log" 2>&1; then
      status=1
    fi
  done
  return $status
}

# Every failing test of a run, one per line.
failed_tests() {
  grep -o '^\[  FAILED  \] [A-Za-z0-9_]*\.[A-Za-z0-9_]*' "$1" | sed 's/^\[  FAILED  \] //' | sort -u || true
}

# "N failed: first three" for the table, the rule's own test (if any) first.
summary() {
  local failed n
  failed=$(failed_tests "$1")
  n=$(printf '%s' "$failed" | grep -c . || true)
  if [ -n "${2:-}" ]; then
    failed=$(printf '%s\n' "$2"; printf '%s\n' "$failed" | grep -vxF "$2" || true)
  fi
  echo "$n failed: $(printf '%s\n' "$failed" | head -n 3 | paste -sd, -)"
}

# A static_assert in a test source that no longer holds kills a mutant at
# compile time; prints where, or nothing.
static_assert_kill() {
  grep -m 1 -oE '[^ ]*/tests/[^ :]+:[0-9]+:[0-9]+: error: static assertion failed' "$1" |
    sed -E "s|^.*/tests/|tests/|; s|:[0-9]+: error: static assertion failed| static_assert|" || true
}

parse_list
selected=()
for i in "${!names[@]}"; do
  if [ -z "$filter" ] || [[ ${names[i]} =~ $filter ]]; then selected+=("$i"); fi
done
[ ${#selected[@]} -gt 0 ] || { echo "mutate.sh: no mutation matches '$filter'" >&2; exit 2; }

if $check_only; then
  triples=()
  for i in "${selected[@]}"; do triples+=("$repo/${files[i]}" "${froms[i]}" "${tos[i]}"); done
  applies=$(apply_mutation --dry-run "${triples[@]}" 2>&1 || true)
  stale=0 k=0
  for i in "${selected[@]}"; do
    problems=$(check_record "$i" "$(printf '%s\n' "$applies" | sed -n "s/^$k: //p")")
    k=$((k + 1))
    [ -z "$problems" ] && continue
    stale=$((stale + 1))
    printf '%s\n' "$problems" | sed "s|^|STALE ${names[i]} (${files[i]}): |"
  done
  echo "mutate.sh --check: $((${#selected[@]} - stale)) of ${#selected[@]} records apply ($list)"
  [ "$stale" -eq 0 ] || { echo "mutate.sh: move the stale records to where their rules are now" >&2; exit 1; }
  exit 0
fi

all_targets=$(for i in "${selected[@]}"; do echo "${tests[i]}"; done | tr ' ' '\n' | sort -u | paste -sd' ' -)
echo "mutate.sh: ${#selected[@]} mutations, scratch $scratch, tests: $all_targets"
copy_tree
# A run stopped mid-mutation (Ctrl-C, kill) left objects built from the mutant,
# newer than the original the copy restored: make would keep them.
[ ! -f "$scratch/mutated" ] || touch "$src/$(cat "$scratch/mutated")"
# ccache (if installed) makes rebuilding a restored original a cache hit.
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake -S "$src" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DHYDRO_BUILD_FIRMWARE=OFF \
      -DHYDRO_WERROR=OFF "${launcher[@]}" >"$logs/configure.log" 2>&1 ||
  { cat "$logs/configure.log"; echo "mutate.sh: configure failed" >&2; exit 1; }
cmake --build "$build" -j "$jobs" --target $all_targets >"$logs/baseline-build.log" 2>&1 ||
  { tail -n 40 "$logs/baseline-build.log"; echo "mutate.sh: the unmutated tree does not build" >&2; exit 1; }
if ! run_tests "$logs/baseline-tests.log" $all_targets; then
  tail -n 40 "$logs/baseline-tests.log"
  echo "mutate.sh: tests fail on the unmutated tree; fix that first" >&2
  exit 1
fi

results=()
survivors=0
started=$SECONDS
for i in "${selected[@]}"; do
  name=${names[i]} file="$src/${files[i]}"
  cp "$file" "$scratch/original"
  t0=$SECONDS
  if ! apply_mutation "$file" "${froms[i]}" "${tos[i]}" 2>"$logs/$name.apply.log"; then
    results+=("$(printf '%-30s %-9s %s' "$name" "STALE" "$(cat "$logs/$name.apply.log")")")
    survivors=$((survivors + 1))
    continue
  fi
  echo "${files[i]}" >"$scratch/mutated"
  if ! cmake --build "$build" -j "$jobs" --target ${tests[i]} >"$logs/$name.build.log" 2>&1; then
    by=$(static_assert_kill "$logs/$name.build.log")
    if [ -n "$by" ]; then
      outcome="killed" by="at compile time: $by"
    else
      outcome="NO-BUILD" by="the mutant does not compile: $logs/$name.build.log"
      survivors=$((survivors + 1))
    fi
  elif run_tests "$logs/$name.tests.log" ${tests[i]}; then
    outcome="SURVIVED" by="${rules[i]}"
    survivors=$((survivors + 1))
  elif [ -n "${expects[i]}" ] && ! failed_tests "$logs/$name.tests.log" | grep -qxF "${expects[i]}"; then
    # Caught, but not by the test written for this rule: that test is weak.
    outcome="MISSED" by="${expects[i]} passed ($(summary "$logs/$name.tests.log"))"
    survivors=$((survivors + 1))
  else
    outcome="killed" by=$(summary "$logs/$name.tests.log" "${expects[i]}")
    grep -q '^\[  FAILED  \]' "$logs/$name.tests.log" || by="crash or timeout: $logs/$name.tests.log"
  fi
  # Written anew (not cp -p): a fresh mtime makes make rebuild the original.
  cat "$scratch/original" >"$file"
  rm -f "$scratch/mutated"
  results+=("$(printf '%-30s %-9s %4ss  %s' "$name" "$outcome" $((SECONDS - t0)) "$by")")
done
# Leave the scratch build matching the tree.
cmake --build "$build" -j "$jobs" --target $all_targets >"$logs/final-build.log" 2>&1 || true

echo
printf '%-30s %-9s %5s  %s\n' "mutation" "result" "time" "failing tests (first three) / the rule left unguarded"
for r in "${results[@]}"; do echo "$r"; done
echo
echo "$((${#selected[@]} - survivors)) of ${#selected[@]} killed in $((SECONDS - started)) s; logs in $logs"
if [ "$survivors" -gt 0 ]; then
  echo "mutate.sh: $survivors mutation(s) not killed" >&2
  exit 1
fi
