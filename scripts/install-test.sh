#!/usr/bin/env bash
# The install test (docs/packaging.md), as root on a Debian 12 machine where
# the hydroctl packages are not installed:
#   1. dpkg -i the hydroctl and hydroctl-sim packages of this machine's
#      architecture (from dist/; scripts/package.sh builds them if missing)
#   2. --version, `hydroctl config check`, `systemd-analyze verify` on the
#      installed units, the user, group, modes and directories postinst made
#   3. hydrod from the installed paths as hydrod.service runs it (user and
#      group hydroctl, supplementary group dialout, umask 0027, its state and
#      runtime directories, its config) against the packaged mega-sim, with
#      serial.port set in /etc/hydroctl/hydroctl.json as the operator would;
#      until it has dosed and measured again after mixing (one cycle);
#      then hydrod@east and hydrod@west (the template's ExecStart and
#      directories) on two mega-sims at once, each dosing only its own;
#      an operator not in group hydroctl is refused, one who joined it is not
#   The commands of README.md's package install block are the ones this test
#   performs (it fails when the README gains one it does not run).
#   4. dpkg -r (config and state stay), dpkg -P (both gone); lists whatever
#      is left, and removes the test's own user and the hydroctl user.
# systemd need not be PID 1 (it is not in a container): the test does what
# the unit would. Takes about 2 minutes (the default config mixes 60 s).
set -euo pipefail
cd "$(dirname "$0")/.."
[[ $(id -u) -eq 0 ]] || { echo "install-test: run as root" >&2; exit 1; }
arch=$(dpkg --print-architecture)
for p in hydroctl hydroctl-sim hydroctl-firmware; do
  if dpkg-query -W -f='${Status}' "$p" 2> /dev/null | grep -q "ok installed"; then
    echo "install-test: $p is already installed; refusing to touch it" >&2
    exit 1
  fi
done
debs=(dist/hydroctl_*_"$arch".deb dist/hydroctl-sim_*_"$arch".deb)
[[ -f ${debs[0]} && -f ${debs[1]} ]] || ./scripts/package.sh "$arch"
debs=(dist/hydroctl_*_"$arch".deb dist/hydroctl-sim_*_"$arch".deb)

CONFIG=/etc/hydroctl/hydroctl.json
OPERATOR=hydroctl-it-op
had_user=0; getent passwd hydroctl > /dev/null && had_user=1
work=$(mktemp -d /tmp/hydroctl-install-test.XXXXXX)
sim_pid="" hydrod_pid=""
declare -A pids=()
step() { printf '\n=== %s\n' "$*"; }
fail() { echo "install-test: FAIL: $*" >&2; exit 1; }
cleanup() {
  local rc=$?
  trap - EXIT
  [[ -n $hydrod_pid ]] && kill -TERM "$hydrod_pid" 2> /dev/null && wait "$hydrod_pid" 2> /dev/null
  [[ -n $sim_pid ]] && kill -TERM "$sim_pid" 2> /dev/null && wait "$sim_pid" 2> /dev/null
  for p in "${pids[@]}"; do kill -TERM "$p" 2> /dev/null && wait "$p" 2> /dev/null; done
  if ((rc != 0)); then
    tail -n 30 "$work"/*.log 2> /dev/null >&2 || true
  fi
  dpkg --purge hydroctl-sim hydroctl > /dev/null 2>&1 || true
  userdel "$OPERATOR" 2> /dev/null || true
  if ((had_user == 0)); then
    userdel hydroctl 2> /dev/null || true
    groupdel hydroctl 2> /dev/null || true
  fi
  rm -rf "$work" /run/hydroctl-it
  exit $rc
}
trap cleanup EXIT
# An array, not a function: `"${as_hydroctl[@]}" prog &` leaves $! the
# program's own pid (setpriv execs it), so kill reaches it.
as_hydroctl=(setpriv --reuid=hydroctl --regid=hydroctl --init-groups --)

# README.md "Using it on a real rack": the install block, comments dropped.
readme=$(sed -n '/^## Using it on a real rack/,/^## /p' README.md |
         sed -n '/^    sudo apt install/,/^$/p' | sed -e 's/ *#.*//' -e 's/^    //' -e '/^$/d')
expected='sudo apt install ./dist/hydroctl_0.1.0_arm64.deb
hydroctl ports
sudoedit /etc/hydroctl/hydroctl.json
hydroctl config check /etc/hydroctl/hydroctl.json
sudo systemctl start hydrod
sudo usermod -aG hydroctl "$USER"
hydroctl status'
[[ $readme == "$expected" ]] || fail "README.md's install block changed; make this test run it:
$readme"

step "1. dpkg -i ${debs[*]} (README: sudo apt install ./dist/hydroctl_..._ARCH.deb)"
ls -l "${debs[@]}"
dpkg -i "${debs[@]}"

step "2. installed files"
hydrod --version
hydroctl --version
mega-sim --version
hydroctl config check $CONFIG || fail "config check"
systemd-analyze verify /lib/systemd/system/hydrod.service || fail "verify hydrod.service"
# A template is verified through an instance (its config need not exist).
systemd-analyze verify /lib/systemd/system/hydrod@.service || fail "verify hydrod@.service"
id hydroctl
[[ $(stat -c '%a %U:%G' $CONFIG) == "640 root:hydroctl" ]] || fail "$CONFIG is $(stat -c '%a %U:%G' $CONFIG)"
[[ $(stat -c '%a %U:%G' /etc/hydroctl) == "750 root:hydroctl" ]] || fail "/etc/hydroctl is $(stat -c '%a %U:%G' /etc/hydroctl)"
for d in /var/lib/hydroctl /run/hydroctl; do
  [[ $(stat -c '%a %U:%G' $d) == "750 hydroctl:hydroctl" ]] || fail "$d is $(stat -c '%a %U:%G' $d)"
done
[[ -L /etc/systemd/system/multi-user.target.wants/hydrod.service ]] || fail "hydrod.service not enabled"
for m in hydrod.8 hydroctl.1 hydroctl.json.5 mega-sim.1; do
  man -w "${m%.*}" > /dev/null 2>&1 || [[ -f /usr/share/man/man${m##*.}/$m.gz ]] || fail "no man page $m"
done
echo "modes, owners, enablement and man pages as documented"

step "3. hydrod as hydrod.service runs it, against the packaged mega-sim"
hydroctl ports || fail "hydroctl ports"
# README: sudoedit the config, set serial.port (here: mega-sim's pty).
install -d -o hydroctl -g hydroctl -m 0750 /run/hydroctl-it
sed -i 's|"port": "/dev/ttyACM0"|"port": "/run/hydroctl-it/ttyMEGA"|' $CONFIG
grep -q '"port": "/run/hydroctl-it/ttyMEGA"' $CONFIG || fail "could not set serial.port"
hydroctl config check $CONFIG
"${as_hydroctl[@]}" mega-sim --elf /usr/share/hydroctl/sim/hydro-bridge.elf --pty /run/hydroctl-it/ttyMEGA \
  --ph 4.5 --tds-ppm 300 --mix-tau-s 2 < /dev/null > "$work/mega-sim.log" 2>&1 &
sim_pid=$!
for _ in $(seq 100); do [[ -e /run/hydroctl-it/ttyMEGA ]] && break; sleep 0.1; done
[[ -e /run/hydroctl-it/ttyMEGA ]] || fail "mega-sim did not start"
# README: sudo systemctl start hydrod. The unit: User=hydroctl Group=hydroctl SupplementaryGroups=dialout UMask=0027,
# StateDirectory/RuntimeDirectory (made by tmpfiles above), its ExecStart.
exec_start=$(sed -n 's/^ExecStart=//p' /lib/systemd/system/hydrod.service)
echo "ExecStart: $exec_start"
(umask 0027 && exec "${as_hydroctl[@]}" $exec_start) \
  > "$work/hydrod.log" 2>&1 &
hydrod_pid=$!
for _ in $(seq 100); do hydroctl status > /dev/null 2>&1 && break; sleep 0.2; done
hydroctl status || fail "hydrod did not answer on /run/hydroctl/hydrod.sock"
stat -c 'socket: %n %a %U:%G' /run/hydroctl/hydrod.sock

# README: usermod -aG hydroctl "$USER", hydroctl status: refused (exit 3)
# before, allowed after.
useradd --no-create-home --shell /usr/sbin/nologin "$OPERATOR"
op_rc=0; setpriv --reuid="$OPERATOR" --regid="$OPERATOR" --init-groups -- hydroctl status > /dev/null 2>&1 || op_rc=$?
[[ $op_rc -eq 3 ]] || fail "an operator outside group hydroctl got exit $op_rc, not 3"
usermod -aG hydroctl "$OPERATOR"
setpriv --reuid="$OPERATOR" --regid="$OPERATOR" --init-groups -- hydroctl status > /dev/null ||
  fail "an operator in group hydroctl cannot run hydroctl status"
echo "operator: exit 3 outside group hydroctl, 0 after usermod -aG hydroctl"

# One cycle: a dose, 60 s of mixing, the measurement after it.
start=$SECONDS doses=0 measured=0
while ((SECONDS - start < 240)); do
  kill -0 $hydrod_pid 2> /dev/null || fail "hydrod died"
  doses=$(hydroctl history --since 1h --kinds doses --csv 2> /dev/null | tail -n +2 | wc -l)
  measured=$(hydroctl history --since 1h --kinds cycles 2> /dev/null | grep -c ' mixing -> ' || true)
  ((doses > 0 && measured > 0)) && break
  sleep 5
done
echo "after $((SECONDS - start)) s: $doses doses, $measured cycles mixed and measured again"
((doses > 0 && measured > 0)) || fail "no complete dosing cycle in 240 s"
hydroctl history --since 1h --kinds doses,cycles
hydroctl status

step "3b. two reservoirs: hydrod@east and hydrod@west as the template runs them, beside hydrod"
# east starts acid and lean (it must dose), west in band (it must not).
declare -A sim_args=([east]="--ph 4.5 --tds-ppm 300" [west]="--ph 6.0 --tds-ppm 1200")
for n in east west; do
  sed "s|\"port\": \"/run/hydroctl-it/ttyMEGA\"|\"port\": \"/run/hydroctl-it/tty-$n\"|" $CONFIG > /etc/hydroctl/$n.json
  chgrp hydroctl /etc/hydroctl/$n.json && chmod 0640 /etc/hydroctl/$n.json
  # shellcheck disable=SC2086
  "${as_hydroctl[@]}" mega-sim --elf /usr/share/hydroctl/sim/hydro-bridge.elf --pty /run/hydroctl-it/tty-$n \
    ${sim_args[$n]} --mix-tau-s 2 < /dev/null > "$work/mega-sim-$n.log" 2>&1 &
  pids[sim-$n]=$!
  for _ in $(seq 100); do [[ -e /run/hydroctl-it/tty-$n ]] && break; sleep 0.1; done
  # StateDirectory=hydroctl/%i, RuntimeDirectory=hydroctl/%i
  install -d -o hydroctl -g hydroctl -m 0750 /var/lib/hydroctl/$n /run/hydroctl/$n
  # hydrod --instance NAME: /etc/hydroctl/NAME.json, its state and socket, mqtt.device_id NAME
  cmd=$(sed -n 's/^ExecStart=//p' /lib/systemd/system/hydrod@.service | sed "s/%i/$n/g")
  echo "hydrod@$n ExecStart: $cmd"
  # shellcheck disable=SC2086
  (umask 0027 && exec "${as_hydroctl[@]}" $cmd) > "$work/hydrod-$n.log" 2>&1 &
  pids[hydrod-$n]=$!
done
start=$SECONDS east_doses=0
while ((SECONDS - start < 120)); do
  east_doses=$(hydroctl -i east history --since 1h --kinds doses --csv 2> /dev/null | tail -n +2 | wc -l)
  ((east_doses > 0)) && break
  sleep 2
done
sleep 5  # west has had as long to (wrongly) dose
west_doses=$(HYDROCTL_INSTANCE=west hydroctl history --since 1h --kinds doses --csv | tail -n +2 | wc -l)
HYDROCTL_INSTANCE=west hydroctl status | sed -n '/Readings/,/TDS/p'
echo "east: $east_doses doses; west (in band): $west_doses doses"
hydroctl status > /dev/null || fail "hydrod (the plain unit) stopped answering beside the instances"
ls -l /run/hydroctl /run/hydroctl/east /run/hydroctl/west
# The plain hydrod stops first: it removes its own socket, not the
# instances' (systemd keeps /run/hydroctl: RuntimeDirectoryPreserve=yes).
grep -qx 'RuntimeDirectoryPreserve=yes' /lib/systemd/system/hydrod.service || fail "hydrod.service would remove /run/hydroctl"
kill -TERM $hydrod_pid
hydrod_rc=0; wait $hydrod_pid || hydrod_rc=$?
hydrod_pid=""
[[ $hydrod_rc -eq 0 ]] || fail "hydrod exited $hydrod_rc on SIGTERM"
echo "hydrod stopped cleanly (exit 0)"
[[ ! -e /run/hydroctl/hydrod.sock ]] || fail "hydrod left its socket"
for n in east west; do
  hydroctl -i $n status > /dev/null || fail "hydrod@$n stopped answering when hydrod stopped"
done
echo "hydrod@east and hydrod@west still answer after hydrod stopped"
kill -TERM $sim_pid; wait $sim_pid 2> /dev/null || true
sim_pid=""
for n in east west; do
  kill -TERM "${pids[hydrod-$n]}"; wait "${pids[hydrod-$n]}" || fail "hydrod@$n did not stop cleanly"
  kill -TERM "${pids[sim-$n]}"; wait "${pids[sim-$n]}" 2> /dev/null || true
  unset "pids[hydrod-$n]" "pids[sim-$n]"
done
((east_doses > 0 && west_doses == 0)) || fail "each instance must dose only its own reservoir"
ls -d /var/lib/hydroctl/*/history.sqlite

rm -rf /run/hydroctl-it
if pgrep -u hydroctl > /dev/null; then fail "processes of user hydroctl left: $(pgrep -u hydroctl -a)"; fi

step "4. dpkg -r, then dpkg -P"
dpkg -r hydroctl-sim hydroctl
[[ ! -e /usr/sbin/hydrod && -f $CONFIG && -d /var/lib/hydroctl ]] || fail "remove: binaries stay or config/state gone"
echo "removed: binaries gone; config and state kept"
dpkg -P hydroctl-sim hydroctl
for f in /etc/hydroctl /var/lib/hydroctl /run/hydroctl /lib/systemd/system/hydrod.service \
         /etc/systemd/system/multi-user.target.wants/hydrod.service /usr/share/doc/hydroctl; do
  [[ ! -e $f ]] || fail "purge left $f"
done
left=$(find /etc /lib/systemd /usr/bin /usr/lib /usr/share /var/lib /run -xdev -name '*hydro*' \
         -not -path '/var/lib/dpkg/*' 2> /dev/null || true)
echo "left after purge: ${left:-nothing}"
[[ -z $left ]] || fail "purge left files"
getent passwd hydroctl > /dev/null && echo "the hydroctl user stays after purge (Debian policy); the test removes it"
echo
echo "install-test: passed"
