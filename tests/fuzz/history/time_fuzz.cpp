// The history's time formats: ISO-8601 UTC as stored and shown
// (daemon/history parse_iso8601_utc, which must round-trip with
// iso8601_utc) and hydroctl's --since/--until forms (parse_time_arg:
// "2h", "@1714557600", "2024-05-01T10:00+02:00", ...).
#include <string>

#include "fuzz_input.hpp"
#include "hydro/cli/cli.hpp"
#include "hydro/history/time.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(hydro::fuzz::as_text(data, size));
  if (const auto ms = hydro::history::parse_iso8601_utc(text)) {
    const std::string shown = hydro::history::iso8601_utc(*ms);
    // 9999-12-31T23:59:60Z (a leap second) is year 10000, which the 4-digit
    // format cannot show; nothing stores such a time.
    if (shown.size() != 24) return 0;
    const auto again = hydro::history::parse_iso8601_utc(shown);
    HYDRO_FUZZ_CHECK(again && *again == *ms, "%s -> %lld -> %s", text.c_str(),
                     static_cast<long long>(*ms), shown.c_str());
  }
  // now: 2024-05-01T10:00:00Z
  (void)hydro::cli::parse_time_arg(text, 1'714'557'600'000);
  return 0;
}
