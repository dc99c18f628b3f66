#!/usr/bin/env bash
# The install layout (cmake/packaging.cmake) without building a package:
# `cmake --install` of each component into a scratch DESTDIR, then
#   - every file the packages promise is there: binaries, both units,
#     sysusers and tmpfiles config, the config at mode 0640, the docs the
#     unit's Documentation= names, the man pages (well-formed roff);
#   - the installed hydrod@.service passes `systemd-analyze verify`;
#   - --version of hydrod, hydroctl and mega-sim names the project version;
#   - `hydroctl flash` runs avrdude with firmware-bridge/README.md's recipe
#     on the installed image;
#   - the maintainer scripts parse as POSIX sh (dpkg runs them with /bin/sh).
# scripts/install-test.sh does the real thing (dpkg -i, run, purge) as root.
set -euo pipefail
build=$1 source=$2 version=$3
dest=$(mktemp -d)
trap 'rm -rf "$dest"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

for c in hydroctl firmware sim; do
  DESTDIR=$dest cmake --install "$build" --component "$c" > /dev/null
done
prefix=$(sed -n 's/^CMAKE_INSTALL_PREFIX:PATH=//p' "$build/CMakeCache.txt")
root=$dest$prefix
[[ -d $root ]] || fail "nothing installed under $root"
(cd "$dest" && find . -type f | sort)

expect=(sbin/hydrod bin/hydroctl bin/mega-sim
        lib/systemd/system/hydrod.service lib/systemd/system/hydrod@.service
        lib/systemd/system/hydroctl-backup.service lib/systemd/system/hydroctl-backup.timer
        lib/sysusers.d/hydroctl.conf lib/tmpfiles.d/hydroctl.conf
        share/doc/hydroctl/README.md share/doc/hydroctl/configuration.md share/doc/hydroctl/copyright
        share/doc/hydroctl/changelog.gz share/doc/hydroctl-firmware/copyright share/doc/hydroctl-sim/copyright
        share/man/man8/hydrod.8.gz share/man/man1/hydroctl.1.gz share/man/man5/hydroctl.json.5.gz
        share/man/man1/mega-sim.1.gz share/bash-completion/completions/hydroctl
        share/hydroctl/firmware/hydro-bridge.hex share/hydroctl/firmware/hydro-bridge-low.hex
        share/hydroctl/sim/hydro-bridge.elf share/hydroctl/sim/hydro-bridge-low.elf)
for f in "${expect[@]}"; do [[ -f $root/$f ]] || fail "missing $prefix/$f"; done
config=$(find "$dest" -path '*/hydroctl/hydroctl.json' -not -path '*/doc/*')
[[ -n $config ]] || fail "no etc/hydroctl/hydroctl.json"
[[ $(stat -c %a "$config") == 640 ]] || fail "$config has mode $(stat -c %a "$config"), not 0640"

# Documentation= of the unit points at installed files.
for doc in $(sed -n 's/^Documentation=//p' "$source/systemd/hydrod.service"); do
  case $doc in
    file:///usr/*) [[ -f $root/${doc#file:///usr/} ]] || fail "Documentation= $doc is not installed" ;;
    man:*) page=${doc#man:}; name=${page%(*}; sec=${page#*(}; sec=${sec%)}
           [[ -f $root/share/man/man$sec/$name.$sec.gz ]] || fail "Documentation= $doc is not installed" ;;
  esac
done
for m in "$root"/share/man/man*/*.gz; do
  out=$(zcat "$m" | groff -man -ww -z 2>&1) || fail "groff failed on $m"
  [[ -z $out ]] || fail "groff warns on $m: $out"
done

# The installed template, pointed at the installed binaries.
d=$(mktemp -d); trap 'rm -rf "$dest" "$d"' EXIT
sed -e "s|/usr/bin/|$root/bin/|g; s|/usr/sbin/|$root/sbin/|g" "$root/lib/systemd/system/hydrod@.service" > "$d/hydrod@.service"
out=$(systemd-analyze verify --man=no "$d/hydrod@.service" 2>&1) || fail "verify hydrod@.service: $out"
out=$(grep -v '^hydrod@i.service: Command' <<< "$out" || true)
[[ -z $out ]] || fail "verify hydrod@.service warned: $out"
grep -q '^ExecStart=/usr/sbin/hydrod --instance %i$' \
  "$root/lib/systemd/system/hydrod@.service" || fail "hydrod@.service ExecStart is not per instance"

for p in sbin/hydrod bin/hydroctl bin/mega-sim; do
  out=$("$root/$p" --version)
  p=${p#*/}
  [[ $out == "$p $version"* ]] || fail "$p --version said '$out'"
  echo "$out"
done

# The flashing recipe is firmware-bridge/README.md's, word for word.
recipe=$(sed -n '/^    avrdude -p atmega2560/{N;p}' "$source/firmware-bridge/README.md" | tr -s ' \\\n' ' ' |
         sed -e 's/^ //' -e 's/ $//' -e 's|flash:w:[^ ]*/hydro-bridge.hex:i|flash:w:IMAGE:i|')
image=$root/share/hydroctl/firmware/hydro-bridge.hex
flash=$("$root/bin/hydroctl" flash --dry-run --hex "$image" | sed "s|flash:w:$image:i|flash:w:IMAGE:i|")
[[ -n $recipe && $flash == "$recipe" ]] || fail "hydroctl flash runs '$flash', README says '$recipe'"
for f in "$source"/scripts/packaging/hydroctl/{postinst,prerm,postrm}; do
  sh -n "$f" || fail "$f is not valid sh"
done
echo "install tree: ok"
