#!/usr/bin/env bash
# Coverage-guided fuzzing of every parser that takes outside input
# (docs/fuzzing.md): libFuzzer targets under ASan + UBSan, built with clang in
# build/fuzz (preset "fuzz"), each run on its committed corpus.
#
#   scripts/fuzz.sh --list                   the targets
#   scripts/fuzz.sh TARGET|all SECONDS [options] [-- libFuzzer flags]
#   scripts/fuzz.sh --ci                     every target for FUZZ_CI_SECONDS (10) each
#                                            (scripts/test.sh, CI: 20 s)
#   scripts/fuzz.sh --build-only             build every target, run none
# Options:
#   --runs N     stop a target after N executions (and at SECONDS at the latest)
#   --merge      add the new inputs that raise coverage to tests/fuzz/corpus/TARGET
#   --jobs N     fuzz N targets at once (default 1; --ci: 2)
#   --no-build   use build/fuzz as it is (the ctest fuzz.<name> tests do)
# Prints libFuzzer's final stats and one summary line per target; exits 1 if
# any target found a crash (the input is under build/fuzz/artifacts/).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
build=$root/build/fuzz
fuzzdir=$root/tests/fuzz

targets() { sed -n 's/^hydro_fuzz_target(\([a-z_]*\) .*/\1/p' "$fuzzdir/CMakeLists.txt"; }
harness() { sed -n "s/^hydro_fuzz_target($1 *\([^ ]*\).*/\1/p" "$fuzzdir/CMakeLists.txt"; }

usage() { sed -n '2,17s/^# \{0,1\}//p' "$0" >&2; exit 2; }

build_targets() {
  # clang, its sanitizer runtimes and libFuzzer only where fuzzing runs.
  ./scripts/install-deps.sh --fuzz
  [[ -f $build/CMakeCache.txt ]] || cmake --preset fuzz >/dev/null
  cmake --build --preset fuzz --target "${@/#/fuzz_}"
}

if [[ ${1:-} == --list ]]; then
  for t in $(targets); do
    printf '%-18s %s\n' "$t" "$(head -n1 "$fuzzdir/$(harness "$t")" | sed 's|^// *||')"
  done
  exit 0
fi

if [[ ${1:-} == --build-only ]]; then
  build_targets $(targets)
  exit 0
fi

if [[ ${1:-} == --ci ]]; then
  shift
  set -- all "${FUZZ_CI_SECONDS:-10}" --jobs 2 "$@"
fi
(($# >= 2)) || usage
what=$1 seconds=$2; shift 2
[[ $seconds =~ ^[0-9]+$ ]] || usage
runs="" merge=0 jobs=1 build_it=1 extra=()
while (($#)); do
  case $1 in
    --runs) runs=$2; shift 2 ;;
    --merge) merge=1; shift ;;
    --jobs) jobs=$2; shift 2 ;;
    --no-build) build_it=0; shift ;;
    --) shift; extra=("$@"); break ;;
    *) usage ;;
  esac
done
if [[ $what == all ]]; then
  selected=($(targets))
else
  targets | grep -qx "$what" || { echo "fuzz: no target '$what' (see --list)" >&2; exit 2; }
  selected=("$what")
fi

if ((build_it)); then build_targets "${selected[@]}"; fi

mkdir -p "$build/artifacts" "$build/logs"
run_one() {
  local t=$1 exe=$build/tests/fuzz/fuzz_$1 work=$build/corpus/$1 log=$build/logs/$1.log
  local flags=(-max_total_time="$seconds" -print_final_stats=1 -timeout=10 -rss_limit_mb=2048
               -artifact_prefix="$build/artifacts/$t-")
  [[ -n $runs ]] && flags+=(-runs="$runs")
  [[ -f $fuzzdir/dict/$t.dict ]] && flags+=(-dict="$fuzzdir/dict/$t.dict")
  [[ -f $fuzzdir/options/$t ]] && read -ra opts <"$fuzzdir/options/$t" && flags+=("${opts[@]}")
  local inputs=("$fuzzdir/corpus/$t")
  [[ -d $fuzzdir/regressions/$t ]] && inputs+=("$fuzzdir/regressions/$t")
  mkdir -p "$work"
  # New inputs go to the scratch corpus (the first directory), never into the tree.
  local rc=0
  "$exe" "${flags[@]}" "${extra[@]}" "$work" "${inputs[@]}" >"$log" 2>&1 || rc=$?
  if ((merge && rc == 0)); then
    "$exe" -merge=1 "${extra[@]}" "$fuzzdir/corpus/$t" "$work" >>"$log" 2>&1
  fi
  # The last status line: "#1000000 DONE cov: 512 ft: 2717 corp: 464/83Kb ..."
  local status execs rate cov ft finding=none
  status=$(grep -E '^#[0-9]+' "$log" | tail -n1 || true)
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log")
  cov=$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<<"$status")
  ft=$(sed -n 's/.* ft: \([0-9]*\).*/\1/p' <<<"$status")
  if ((rc != 0)); then
    finding=$(grep -m1 -E 'ERROR: (libFuzzer|AddressSanitizer)|runtime error|fuzz invariant failed' "$log" | cut -c1-100)
    finding="${finding:-exit $rc}; input: $(ls -t "$build/artifacts/$t-"* 2>/dev/null | head -n1)"
  fi
  printf '%-18s execs %-9s exec/s %-6s cov %-5s ft %-6s findings: %s\n' \
    "$t" "${execs:-?}" "${rate:-?}" "${cov:-?}" "${ft:-?}" "$finding" >"$build/logs/$t.summary"
  return "$rc"
}

failed=0
for t in "${selected[@]}"; do
  while (($(jobs -rp | wc -l) >= jobs)); do wait -n || failed=1; done
  run_one "$t" &
done
while (($(jobs -rp | wc -l) > 0)); do wait -n || failed=1; done

for t in "${selected[@]}"; do
  echo "--- $t: libFuzzer's final stats"
  grep '^stat::' "$build/logs/$t.log" || tail -n 5 "$build/logs/$t.log"
done
echo "=== fuzz: ${#selected[@]} target(s), ${seconds} s each${runs:+, at most $runs runs}"
for t in "${selected[@]}"; do cat "$build/logs/$t.summary"; done
if ((failed)); then
  echo "fuzz: a target found a crash; log in $build/logs/, input in $build/artifacts/" >&2
  exit 1
fi
