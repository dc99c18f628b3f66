#pragma once
// Wall-clock times as stored (unix epoch milliseconds) and as shown in JSON
// (ISO-8601 UTC with milliseconds, e.g. "2024-05-01T12:00:00.250Z").
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace hydro::history {

std::string iso8601_utc(std::int64_t wall_ms);
// Parses the exact form iso8601_utc() produces, and the same without
// fractional seconds. nullopt for anything else.
std::optional<std::int64_t> parse_iso8601_utc(std::string_view text);

}  // namespace hydro::history
