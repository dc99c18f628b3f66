#!/bin/bash
# hydroctl links no part of the daemon. From `cmake --graphviz` on a fresh
# configure: nothing hydroctl depends on, directly or not, is the daemon's
# app, link session, read-write history, telemetry (Paho) or libsystemd.
# Allowed: config, fis, serial enumeration, the read-only history library,
# and for `fis tune` control-bench's run loop with the pure plant model
# (hydro_bench_loop, hydro_sim_plant, hydro_reservoir: no simavr).
# Usage: link_deps_test.sh SOURCE_DIR
set -euo pipefail
src=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cmake -S "$src" -B "$work" -DHYDRO_BUILD_TESTS=OFF -DHYDRO_BUILD_FIRMWARE=OFF \
      -DHYDRO_COMPONENTS="common;fis;protocol;core;alerts;config;link;history;telemetry;app;cli" \
      --graphviz="$work/deps.dot" >"$work/configure.log" 2>&1 || {
  cat "$work/configure.log"
  exit 1
}
file="$work/deps.dot.hydroctl"
[[ -f $file ]] || { echo "no $file: did cmake --graphviz run?"; exit 1; }
labels=$(grep -o 'label = "[^"]*"' "$file" | sed 's/^label = "//; s/"$//; s/\\n.*//' | sort -u)
echo "hydroctl depends on:"
sed 's/^/  /' <<<"$labels"
bad=$(grep -Ei '^hydro_(app|link|history|telemetry)$|systemd|paho' <<<"$labels" || true)
if [[ -n $bad ]]; then
  echo "FAIL: hydroctl reaches part of the daemon:"
  sed 's/^/  /' <<<"$bad"
  exit 1
fi
# And it does reach what it needs: a graph that lost hydroctl passes nothing.
for need in hydro_cli hydro_config hydro_fis hydro_serial hydro_history_read; do
  grep -qx "$need" <<<"$labels" || { echo "FAIL: $need missing from hydroctl's graph"; exit 1; }
done
echo "ok: no path from hydroctl to app, link, history, telemetry or libsystemd"
