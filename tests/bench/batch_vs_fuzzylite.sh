#!/usr/bin/env bash
# `hydroctl fis eval --batch` against the fuzzylite CLI (Debian package
# `fuzzylite`) on the same readings and the same FIS (config/paper.json,
# written as FLL by fis-to-fll: Discrete terms, min/min/max, Centroid at
# fuzzylite's default resolution of 100), whole processes end to end, in the
# same run, alternating, medians of N runs (docs/performance.md).
#   tests/bench/batch_vs_fuzzylite.sh BUILD_DIR [POINTS] [RUNS]   (200000, 9)
set -euo pipefail
build=$1 points=${2:-200000} runs=${3:-9}
src=$(cd "$(dirname "$0")/../.." && pwd)
hydroctl=${HYDROCTL:-$build/daemon/hydroctl/hydroctl}  # HYDROCTL=another build, to compare
command -v fuzzylite > /dev/null || { echo "needs the fuzzylite CLI: apt-get install fuzzylite" >&2; exit 2; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$build/tests/bench/fis-to-fll" "$src/config/paper.json" > "$work/paper.fll"
# The same readings in both formats: pH uniform in [0, 14], TDS in [0, 2000] ppm, fixed seed.
awk -v n="$points" -v csv="$work/in.csv" -v fld="$work/in.fld" 'BEGIN {
  srand(20240611); print "ph,tds" > csv; print "ph tds" > fld
  for (i = 0; i < n; ++i) { ph = sprintf("%.4f", rand() * 14); tds = sprintf("%.2f", rand() * 2000)
    print ph "," tds > csv; print ph " " tds > fld } }'
TIMEFORMAT='%R %U %S'
measure() {  # prints "wall cpu" of one run of "$@" (stdout to a file, as a user would)
  local t
  t=$( { time "$@" > "$work/out" 2> /dev/null; } 2>&1 )
  awk '{ printf "%.3f %.3f\n", $1, $2 + $3 }' <<< "$t"
}
: > "$work/ours"; : > "$work/fl"
for ((i = 0; i < runs; ++i)); do
  measure "$hydroctl" fis eval --config "$src/config/paper.json" --batch < "$work/in.csv" >> "$work/ours"
  measure fuzzylite -i "$work/paper.fll" -of fld -d "$work/in.fld" -o "$work/out.fld" >> "$work/fl"
done
median() { sort -n | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
ow=$(cut -d' ' -f1 "$work/ours" | median) oc=$(cut -d' ' -f2 "$work/ours" | median)
fw=$(cut -d' ' -f1 "$work/fl" | median) fc=$(cut -d' ' -f2 "$work/fl" | median)
echo "$points readings, medians of $runs runs (s), load average $(cut -d' ' -f1-3 /proc/loadavg)"
printf '%-28s %8s %8s\n' "" wall cpu
printf '%-28s %8.3f %8.3f\n' "hydroctl fis eval --batch" "$ow" "$oc" "fuzzylite (resolution 100)" "$fw" "$fc"
awk -v a="$fw" -v b="$ow" -v c="$fc" -v d="$oc" 'BEGIN { printf "%-28s %7.1fx %7.1fx\n", "hydroctl faster by", a / b, c / d }'
