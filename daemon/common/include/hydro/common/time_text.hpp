#pragma once
// Wall-clock times as the daemon keeps them (unix epoch milliseconds) and as
// every JSON it writes shows them: ISO-8601 UTC with milliseconds, e.g.
// "2024-05-01T12:00:00.250Z". The one formatter for history, state and
// events, so they cannot drift apart.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace hydro::time_text {

// Exact for every int64 (proleptic Gregorian; years past 9999 get more digits).
std::string iso8601_utc(std::int64_t wall_ms);
// Parses the exact form iso8601_utc() produces for years 0000..9999, and the
// same without fractional seconds. nullopt for anything else.
std::optional<std::int64_t> parse_iso8601_utc(std::string_view text);

}  // namespace hydro::time_text
