#include "hydro/alerts/severity.hpp"

#include <array>

namespace hydro::alerts {
namespace {

// Critical: dosing or water stops, or the crop is at risk now. Warning: a
// degraded reading or a check to make today. Info: maintenance.
// One entry a line: tests/alerts/severity_docs_test.sh reads this table.
constexpr std::array kTable{
    CodeSeverity{"sensor_ph", Severity::critical},
    CodeSeverity{"sensor_tds", Severity::critical},
    CodeSeverity{"sensor_temperature", Severity::warning},
    CodeSeverity{"sensor_volume", Severity::warning},
    CodeSeverity{"link_down", Severity::critical},
    CodeSeverity{"readings_unsettled", Severity::warning},
    CodeSeverity{"level_high", Severity::critical},
    CodeSeverity{"level_implausible", Severity::warning},
    CodeSeverity{"probe_worn", Severity::warning},
    CodeSeverity{"calibration_due", Severity::info},
    CodeSeverity{"probe_suspect", Severity::critical},
    CodeSeverity{"pulse_rejected", Severity::warning},
    CodeSeverity{"no_effect_", Severity::critical, true},
    CodeSeverity{"bottle_low_", Severity::warning, true},
    CodeSeverity{"bottle_empty_", Severity::critical, true},
    CodeSeverity{"fill_no_rise", Severity::critical},
    CodeSeverity{"fill_timeout", Severity::critical},
    CodeSeverity{"fill_hourly_limit", Severity::critical},
    CodeSeverity{"fill_capacity", Severity::critical},
    CodeSeverity{"firmware_failsafe", Severity::critical},
    CodeSeverity{"alert_channel_", Severity::warning, true},
};

}  // namespace

const char* to_string(Severity s) {
  switch (s) {
    case Severity::info:
      return "info";
    case Severity::warning:
      return "warning";
    case Severity::critical:
      return "critical";
  }
  return "warning";
}

std::optional<Severity> parse_severity(std::string_view text) {
  for (const auto s : {Severity::info, Severity::warning, Severity::critical})
    if (text == to_string(s)) return s;
  return std::nullopt;
}

std::span<const CodeSeverity> severity_table() { return kTable; }

Severity severity_of(std::string_view code) {
  for (const auto& e : kTable)
    if (e.prefix ? code.starts_with(e.code) : code == e.code) return e.severity;
  return Severity::warning;
}

}  // namespace hydro::alerts
