#!/usr/bin/env bash
# systemd/hydroctl-backup.timer and .service pass `systemd-analyze verify`
# with no output at all (as systemd_unit_test.sh checks hydrod.service), the
# service's sandbox scores "OK" or better, and the service runs the backup
# as hydrod's user with the --keep that the docs state.
set -euo pipefail
timer=$1 service=$2 hydroctl=$3
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
cp "$timer" "$dir/hydroctl-backup.timer"
sed -e "s|^ExecStart=/usr/bin/hydroctl |ExecStart=$hydroctl |" "$service" > "$dir/hydroctl-backup.service"
grep -q "^ExecStart=$hydroctl .* backup /var/lib/hydroctl/backups --keep 7$" "$dir/hydroctl-backup.service" ||
  { echo "ExecStart is not 'hydroctl ... backup /var/lib/hydroctl/backups --keep 7' in $service"; exit 1; }
# --man=no: the Documentation= man page is installed by the package, not here.
out=$(systemd-analyze verify --man=no "$dir/hydroctl-backup.timer" "$dir/hydroctl-backup.service" 2>&1) ||
  { echo "$out"; exit 1; }
if [[ -n $out ]]; then echo "systemd-analyze verify warned:"; echo "$out"; exit 1; fi
sec=$(systemd-analyze security --offline=yes --no-pager "$dir/hydroctl-backup.service" 2>&1 | tail -1)
echo "$sec"
[[ $sec == *"OK"* || $sec == *"SAFE"* ]] || { echo "exposure worse than OK"; exit 1; }
for key in Type=oneshot User=hydroctl Group=hydroctl StateDirectory=hydroctl/backups UMask=0027; do
  grep -q "^$key" "$service" || { echo "missing in $service: $key"; exit 1; }
done
for key in "OnCalendar=" Persistent=true "WantedBy=timers.target"; do
  grep -q "^$key" "$timer" || { echo "missing in $timer: $key"; exit 1; }
done
# The docs say what the units do.
grep -q "hydroctl-backup.timer" "$(dirname "$timer")/../docs/history.md" || { echo "docs/history.md does not name the timer"; exit 1; }
echo "hydroctl-backup.timer/.service: verify clean"
