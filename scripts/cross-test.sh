#!/usr/bin/env bash
# Cross-builds the pure unit tests for the Raspberry Pi architectures and runs
# them under qemu-user-static (CMAKE_CROSSCOMPILING_EMULATOR, set by the
# toolchain files in cmake/toolchains/):
#   scripts/cross-test.sh [arm64] [armhf]        (default: both)
# The suites: common, fis, core (with the paper's FIS), protocol, link (the
# session core), history, the firmware bridge logic and hydroctl. Process,
# pty, broker and simulator tests stay native (scripts/test.sh). Tests that
# start a thread or a process carry the ctest label needs_threads and are
# skipped, each named with the reason: qemu-user 7.2 (Debian 12's) cannot run
# them (cmake/needs-threads.cmake; docs/packaging.md).
# Installs the cross toolchains and ARCH's -dev packages itself. Builds only
# those test programs, -j2, warnings as errors.
set -euo pipefail
cd "$(dirname "$0")/.."

archs=("$@")
((${#archs[@]})) || archs=(arm64 armhf)
# tests/<dir>:<test program>...
SUITES=(common:test_common fis:test_fis core:test_core,test_core_paper_fis protocol:test_protocol
        link:test_link_core history:test_history firmware:test_firmware hydroctl:test_hydroctl)
source scripts/packaging/cross.sh
summary=()
status=0
for arch in "${archs[@]}"; do
  cross_triplet "$arch" > /dev/null || { echo "usage: scripts/cross-test.sh [arm64] [armhf]" >&2; exit 2; }
  build=$(cross_configure "$arch" -DHYDRO_BUILD_FIRMWARE=OFF \
            -DHYDRO_COMPONENTS="common;fis;protocol;firmware;core;alerts;config;link;history;telemetry;app;cli")
  targets=()
  for s in "${SUITES[@]}"; do IFS=, read -ra t <<< "${s#*:}"; targets+=("${t[@]}"); done
  echo "cross-test: $arch: building ${targets[*]}"
  cmake --build "$build" -j2 --target "${targets[@]}"
  passed=0 failed=0 skipped=0
  for s in "${SUITES[@]}"; do
    dir=${s%%:*}
    # Only the programs built above: the others in the directory (pty,
    # process, fuzzylite tests) show as *_NOT_BUILT and are left out. So are
    # the tests labelled needs_threads (cmake/needs-threads.cmake): this
    # machine's qemu-user 7.2 hangs (arm64) or crashes (armhf) at a thread's
    # or a child's start; on a Pi they run with the others.
    log=$build/ctest-$dir.log
    ctest --test-dir "$build/tests/$dir" -j2 --timeout 300 --output-on-failure -E 'NOT_BUILT|_process$' \
          -LE needs_threads > "$log" 2>&1 || status=1
    # "100% tests passed, 0 tests failed out of 57"
    read -r fail total < <(sed -nE 's/.* ([0-9]+) tests? failed out of ([0-9]+).*/\1 \2/p' "$log" | tail -1; echo)
    fail=${fail:-0} total=${total:-0}
    ((total > 0)) || { echo "cross-test: $arch $dir ran no test"; cat "$log"; status=1; }
    ((fail == 0)) || sed -n '/tests failed out of/,$p' "$log"
    # "  Test  #12: HistoryTest.CrashMidDoseIsRecoveredAsInterrupted"
    mapfile -t skip < <(ctest --test-dir "$build/tests/$dir" -N -L needs_threads -E 'NOT_BUILT' |
                        sed -nE 's/^ *Test +#[0-9]+: //p')
    for t in "${skip[@]}"; do
      echo "cross-test: $arch $dir: skipped $t (needs_threads: qemu-user cannot start a thread or a process here)"
    done
    echo "cross-test: $arch $dir: $((total - fail)) passed, $fail failed, ${#skip[@]} skipped (needs_threads)"
    passed=$((passed + total - fail)) failed=$((failed + fail)) skipped=$((skipped + ${#skip[@]}))
  done
  summary+=("$arch: $passed passed, $failed failed, $skipped skipped (needs_threads)")
done
printf 'cross-test: %s\n' "${summary[@]}"
exit $status
