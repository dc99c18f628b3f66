#!/bin/bash
# The alerts' severity table (daemon/alerts/src/severity.cpp) names every
# alarm code hydrod raises, and docs/alerts.md lists each with the same
# severity. A new alarm in the core or the app without a severity, or a
# severity changed in one place only, fails this test.
# Usage: severity_docs_test.sh SOURCE_DIR
set -euo pipefail
cd "$1"
table=daemon/alerts/src/severity.cpp
doc=docs/alerts.md
# code severity, a prefix written as code*.
src=$(grep -oE 'CodeSeverity\{"[a-z_0-9]+", Severity::[a-z]+(, true)?\}' "$table" |
      sed -E 's/CodeSeverity\{"([a-z_0-9]+)", Severity::([a-z]+)(, true)?\}/\1\3 \2/; s/, true/*/' | sort)
docs=$(grep -oE '^\| `[a-z_0-9]+\*?` \| (critical|warning|info) \|' "$doc" |
       sed -E 's/^\| `([^`]+)` \| ([a-z]+) \|/\1 \2/' | sort)
if (( $(wc -l <<<"$src") < 15 )); then
  echo "FAIL: read only $(wc -l <<<"$src") entries from $table; has its form changed?"
  exit 1
fi
if [[ $src != "$docs" ]]; then
  echo "FAIL: $doc's severity table differs from $table:"
  diff <(echo "$src") <(echo "$docs") || true
  exit 1
fi
# The codes raised: raise(now, out, "code", ...), the watched sensors'
# {ph_, "sensor_ph", ...}, the fill lockouts' {FillOutcome::x, "fill_x", ...},
# the probe-health constants and the app's firmware_failsafe.
raised=$( { grep -ohE 'raise\(now, out, "[a-z_0-9]+",' daemon/core/src/*.cpp | sed -E 's/.*"(.*)",/\1/'
            grep -ohE '\{[a-z]+_, "sensor_[a-z]+"' daemon/core/src/*.cpp | sed -E 's/.*"(.*)"/\1/'
            grep -ohE 'FillOutcome::[a-z_]+, "[a-z_]+"' daemon/core/src/*.cpp | sed -E 's/.*"(.*)"/\1/'
            grep -ohE 'raise\(now, out, "[a-z_]+" \+' daemon/core/src/*.cpp | sed -E 's/.*"(.*)".*/\1*/'
            grep -ohE 'constexpr std::string_view k[A-Za-z]+ = "[a-z_]+"' daemon/core/include/hydro/core/probe_health.hpp | sed -E 's/.*"(.*)"/\1/'
            grep -ohE 'kFailsafeAlarm = "[a-z_]+"' daemon/app/src/daemon.cpp | sed -E 's/.*"(.*)"/\1/'
          } | sort -u)
if (( $(wc -w <<<"$raised") < 15 )); then
  echo "FAIL: found only $(wc -w <<<"$raised") raised codes; has the way the core raises changed?"
  exit 1
fi
missing=()
for code in $raised; do
  grep -qE "^${code//\*/\\*} " <<<"$src" || missing+=("$code")
done
if (( ${#missing[@]} )); then
  echo "FAIL: alarm codes raised without a severity in $table:"
  printf '  %s\n' "${missing[@]}"
  exit 1
fi
echo "ok: $(wc -w <<<"$raised") raised codes, $(wc -l <<<"$src") severities, $doc in step"
