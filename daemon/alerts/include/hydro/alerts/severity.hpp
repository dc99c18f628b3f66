#pragma once
// How urgent each alarm code hydrod raises is, in one table (docs/alerts.md
// lists it; tests/alerts/severity_docs_test.sh keeps both and the codes the
// core and the app raise in step). Pure.
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

namespace hydro::alerts {

enum class Severity : std::uint8_t { info = 0, warning = 1, critical = 2 };

const char* to_string(Severity s);  // "info", "warning", "critical"
std::optional<Severity> parse_severity(std::string_view text);

struct CodeSeverity {
  std::string_view code;  // exact code, or a prefix when `prefix`
  Severity severity;
  bool prefix = false;  // "no_effect_" matches no_effect_ph_up, ...
};

std::span<const CodeSeverity> severity_table();
// A code the table does not know (a newer alarm) is a warning: sent, but held
// in quiet hours, rather than lost or waking anyone.
Severity severity_of(std::string_view code);

}  // namespace hydro::alerts
