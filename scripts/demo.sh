#!/usr/bin/env bash
# The main job: hydrod controlling a simulated rack. Installs what is
# missing, builds, starts mega-sim (the real hydro-bridge firmware in simavr)
# with a reservoir off band (pH 4.5, TDS 300 ppm), starts hydrod on it with
# config/demo.json, and shows `hydroctl status --watch` until Ctrl-C, which
# stops everything cleanly (hydrod sends STOP to the firmware; mega-sim quits).
#
# Environment:
#   DEMO_SECONDS=N    run N seconds without the live view, then print the final
#                     status and the history summary and exit 0 (for tests, CI)
#   DEMO_BUILD_DIR=D  use an existing build in D and skip install and build
#   DEMO_PH, DEMO_TDS_PPM, DEMO_VOLUME_L   the reservoir's starting state
# `scripts/demo.sh --targets` prints the build targets the demo needs.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD

# Only what the demo runs (the firmware target also makes the active-low
# ELF, a few seconds): building everything compiles every test first, which
# on a fresh clone kept the reservoir off screen for many minutes.
demo_targets=(hydrod hydroctl mega-sim hydro_firmware)
if [[ ${1:-} == --targets ]]; then
  echo "${demo_targets[@]}"
  exit 0
fi

if [[ -z ${DEMO_BUILD_DIR:-} ]]; then
  ./scripts/install-deps.sh
  cmake --preset dev >/dev/null
  cmake --build --preset dev --target "${demo_targets[@]}"
  build=$root/build/dev
else
  build=$(cd "$DEMO_BUILD_DIR" && pwd)
fi
mega_sim=$build/firmware-bridge/sim/mega-sim
elf=$build/firmware-bridge/firmware/hydro-bridge.elf
hydrod=$build/daemon/app/hydrod
hydroctl=$build/daemon/hydroctl/hydroctl
for f in "$mega_sim" "$elf" "$hydrod" "$hydroctl"; do
  [[ -x $f || -f $f ]] || { echo "demo: $f is missing (build failed?)" >&2; exit 1; }
done

dir=$(mktemp -d /tmp/hydroctl-demo.XXXXXX)
sim_pid="" hydrod_pid=""
cleanup() {
  local rc=$?
  trap - EXIT INT TERM
  # hydrod first: it sends STOP (all relays off) while the Mega is still there.
  if [[ -n $hydrod_pid ]] && kill -0 "$hydrod_pid" 2>/dev/null; then
    kill -TERM "$hydrod_pid"; wait "$hydrod_pid" 2>/dev/null || rc=1
  fi
  if [[ -n $sim_pid ]] && kill -0 "$sim_pid" 2>/dev/null; then
    kill -TERM "$sim_pid"; wait "$sim_pid" 2>/dev/null || true
  fi
  if ((rc != 0)); then
    echo "demo: failed; last lines of the logs:" >&2
    tail -n 20 "$dir/hydrod.log" "$dir/mega-sim.log" >&2 2>/dev/null || true
  fi
  rm -rf "$dir"
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 0' INT TERM

echo "demo: mega-sim with the real firmware, reservoir at pH ${DEMO_PH:-4.5}, TDS ${DEMO_TDS_PPM:-300} ppm"
# Own sessions (setsid): Ctrl-C reaches only the live view; the trap then
# stops hydrod before mega-sim, so its STOP still reaches the firmware.
setsid "$mega_sim" --elf "$elf" --pty "$dir/ttyMEGA" --control "$dir/mega-sim.sock" --speed 1 \
  --ph "${DEMO_PH:-4.5}" --tds-ppm "${DEMO_TDS_PPM:-300}" --volume-l "${DEMO_VOLUME_L:-20}" \
  --mix-tau-s 2 </dev/null >"$dir/mega-sim.log" 2>&1 &
sim_pid=$!
for _ in $(seq 100); do [[ -e $dir/ttyMEGA ]] && break; sleep 0.1; done
[[ -e $dir/ttyMEGA ]] || { echo "demo: mega-sim did not start" >&2; exit 1; }

echo "demo: hydrod with config/demo.json (logs: $dir/hydrod.log)"
setsid "$hydrod" --config "$root/config/demo.json" --state-dir "$dir/state" \
  --socket "$dir/hydrod.sock" --port "$dir/ttyMEGA" >"$dir/hydrod.log" 2>&1 &
hydrod_pid=$!
export HYDROCTL_SOCKET=$dir/hydrod.sock
for _ in $(seq 100); do "$hydroctl" status >/dev/null 2>&1 && break; sleep 0.1; done
"$hydroctl" status >/dev/null || { echo "demo: hydrod did not start" >&2; exit 1; }

if [[ -n ${DEMO_SECONDS:-} ]]; then
  end=$((SECONDS + DEMO_SECONDS))
  while ((SECONDS < end)); do
    kill -0 "$hydrod_pid" 2>/dev/null || { echo "demo: hydrod died" >&2; exit 1; }
    sleep 1
  done
  echo "=== status after ${DEMO_SECONDS} s"
  "$hydroctl" status
  echo "=== history"
  "$hydroctl" history --kinds doses,alarms,cycles
  exit 0
fi

echo "demo: Ctrl-C stops everything"
# hydroctl ends on Ctrl-C; the EXIT trap then stops hydrod and mega-sim.
"$hydroctl" status --watch 1 || true
