#!/usr/bin/env bash
# hydroctl's bash completion (daemon/hydroctl/completion/hydroctl.bash), run
# in bash as the shell runs it: COMP_WORDS/COMP_CWORD in, COMPREPLY out.
# Its candidates come from `hydroctl __complete`, so these cases check that
# the commands, their options and their words reach the shell.
set -euo pipefail
script=$1 hydroctl=$2
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
ln -s "$(realpath "$hydroctl")" "$dir/hydroctl"
export PATH="$dir:$PATH"
# shellcheck source=/dev/null
source "$script"

# The words typed so far; the last one is the word being completed.
offers() {
  COMP_WORDS=(hydroctl "$@")
  COMP_CWORD=$#
  COMPREPLY=()
  _hydroctl 2>/dev/null || true
  printf '%s\n' "${COMPREPLY[@]}"
}
fail=0
expect() {  # WANTED WORDS...: WANTED is among the candidates
  local want=$1 got
  shift
  got=$(offers "$@")
  if ! grep -qxF -- "$want" <<<"$got"; then
    echo "FAIL: 'hydroctl $*<TAB>' does not offer '$want':" $got
    fail=1
  fi
}
expect_not() {  # UNWANTED WORDS...
  local unwanted=$1 got
  shift
  got=$(offers "$@")
  if grep -qxF -- "$unwanted" <<<"$got"; then
    echo "FAIL: 'hydroctl $*<TAB>' offers '$unwanted'"
    fail=1
  fi
}
expect_none() {  # WORDS...: nothing is offered (the shell falls back to file names)
  if [[ -n $(offers "$@") ]]; then
    echo "FAIL: 'hydroctl $*<TAB>' offers:" $(offers "$@")
    fail=1
  fi
}

expect status st
expect --socket --so
expect --json status --j
expect --watch status ""
expect ph_down dose ""
expect water dose w
expect ph_up -i rack1 dose ph_
expect ack alarms ""
expect tds calibrate ""
expect --point calibrate ph --
expect ph_down tune reset ""
expect tomato profile set ""
expect --stage profile set tomato --s
expect --keep backup /tmp --k
expect --state-dir restore a.tar --st
expect_none backup --keep ""
expect --explain fis eval --
expect check config ""
expect_none history --since ""
expect_not tomato profile clear ""
expect_not --stage dose ""
expect_none frobnicate ""

# Every command in hydroctl --help is completed.
commands=$("$hydroctl" --help | sed -n '/^commands:/,/^$/p' | awk 'NR > 1 && /^  [a-z]/ {print $1}')
[[ -n $commands ]] || { echo "FAIL: no commands in hydroctl --help"; fail=1; }
for c in $commands; do expect "$c" ""; done

# None of this reached a daemon: a completion must never run a command.
[[ $fail == 0 ]] && echo "bash completion: all cases pass"
exit $fail
