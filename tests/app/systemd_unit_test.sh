#!/usr/bin/env bash
# systemd/hydrod.service passes `systemd-analyze verify` with no warning at
# all (an unknown or misspelt key is only a warning there, so any output
# fails), and its hardening scores "OK" or better in `systemd-analyze security`.
# verify checks that ExecStart exists, so a copy points it at the built hydrod.
set -euo pipefail
unit=$1 hydrod=$2
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
sed "s|^ExecStart=/usr/bin/hydrod |ExecStart=$hydrod |" "$unit" > "$dir/hydrod.service"
grep -q "^ExecStart=$hydrod " "$dir/hydrod.service" || { echo "ExecStart line not found in $unit"; exit 1; }

out=$(systemd-analyze verify "$dir/hydrod.service" 2>&1) || { echo "$out"; exit 1; }
if [[ -n $out ]]; then echo "systemd-analyze verify warned:"; echo "$out"; exit 1; fi

sec=$(systemd-analyze security --offline=yes --no-pager "$dir/hydrod.service" 2>&1 | tail -1)
echo "$sec"
[[ $sec == *"OK"* || $sec == *"SAFE"* ]] || { echo "exposure worse than OK"; exit 1; }

for key in Type=notify WatchdogSec= Restart=on-failure User=hydroctl Group=hydroctl \
           SupplementaryGroups=dialout StateDirectory=hydroctl RuntimeDirectory=hydroctl \
           DevicePolicy=closed "DeviceAllow=char-ttyACM rw" "DeviceAllow=char-ttyUSB rw" \
           ProtectSystem=strict "ExecReload=/bin/kill -HUP"; do
  grep -q "^$key" "$unit" || { echo "missing: $key"; exit 1; }
done
echo "hydrod.service: verify clean"
