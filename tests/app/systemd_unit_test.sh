#!/usr/bin/env bash
# systemd/hydrod.service passes `systemd-analyze verify` with no warning at
# all (an unknown or misspelt key is only a warning there, so any output
# fails), and its hardening scores "OK" or better in `systemd-analyze security`.
# verify checks that ExecStart and ExecReload exist, so a copy points them at
# the built hydrod and hydroctl.
set -euo pipefail
unit=$1 hydrod=$2 hydroctl=$3
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
sed -e "s|^ExecStart=/usr/sbin/hydrod |ExecStart=$hydrod |" \
    -e "s|^ExecReload=/usr/bin/hydroctl |ExecReload=$hydroctl |" "$unit" > "$dir/hydrod.service"
grep -q "^ExecStart=$hydrod " "$dir/hydrod.service" || { echo "ExecStart line not found in $unit"; exit 1; }
grep -q "^ExecReload=$hydroctl .* reload$" "$dir/hydrod.service" || { echo "ExecReload is not 'hydroctl ... reload' in $unit"; exit 1; }

# --man=no: the Documentation= man page is installed by the package, not here.
out=$(systemd-analyze verify --man=no "$dir/hydrod.service" 2>&1) || { echo "$out"; exit 1; }
if [[ -n $out ]]; then echo "systemd-analyze verify warned:"; echo "$out"; exit 1; fi

sec=$(systemd-analyze security --offline=yes --no-pager "$dir/hydrod.service" 2>&1 | tail -1)
echo "$sec"
[[ $sec == *"OK"* || $sec == *"SAFE"* ]] || { echo "exposure worse than OK"; exit 1; }

for key in Type=notify WatchdogSec= Restart=on-failure User=hydroctl Group=hydroctl \
           SupplementaryGroups=dialout StateDirectory=hydroctl RuntimeDirectory=hydroctl \
           RuntimeDirectoryPreserve=yes \
           DevicePolicy=closed "DeviceAllow=char-ttyACM rw" "DeviceAllow=char-ttyUSB rw" \
           ProtectSystem=strict "ExecReload=/usr/bin/hydroctl --socket /run/hydroctl/hydrod.sock reload"; do
  grep -q "^$key" "$unit" || { echo "missing: $key"; exit 1; }
done
echo "hydrod.service: verify clean"
