#include "hydro/common/time_text.hpp"

#include <chrono>
#include <cstdio>

namespace hydro::time_text {

namespace chr = std::chrono;

std::string iso8601_utc(std::int64_t wall_ms) {
  // Howard Hinnant's civil_from_days: exact for every proleptic Gregorian date.
  const std::int64_t ms = ((wall_ms % 1000) + 1000) % 1000;
  const std::int64_t secs = (wall_ms - ms) / 1000;
  const std::int64_t sod = ((secs % 86400) + 86400) % 86400;
  const std::int64_t z = (secs - sod) / 86400 + 719468;
  const std::int64_t era = (z >= 0 ? z : z - 146096) / 146097;
  const std::int64_t doe = z - era * 146097;
  const std::int64_t yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const std::int64_t doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const std::int64_t mp = (5 * doy + 2) / 153;
  const std::int64_t d = doy - (153 * mp + 2) / 5 + 1;
  const std::int64_t m = mp < 10 ? mp + 3 : mp - 9;
  const std::int64_t y = yoe + era * 400 + (m <= 2 ? 1 : 0);
  char buf[128];
  std::snprintf(buf, sizeof buf, "%04lld-%02lld-%02lldT%02lld:%02lld:%02lld.%03lldZ",
                static_cast<long long>(y), static_cast<long long>(m), static_cast<long long>(d),
                static_cast<long long>(sod / 3600), static_cast<long long>(sod % 3600 / 60),
                static_cast<long long>(sod % 60), static_cast<long long>(ms));
  return buf;
}

std::optional<std::int64_t> parse_iso8601_utc(std::string_view text) {
  int y = 0, mo = 0, d = 0, h = 0, mi = 0, s = 0, ms = 0, n = 0;
  const std::string str(text);
  bool ok = false;
  if (str.size() == 24) {
    ok = std::sscanf(str.c_str(), "%4d-%2d-%2dT%2d:%2d:%2d.%3dZ%n", &y, &mo, &d, &h, &mi, &s, &ms,
                     &n) == 7 && n == 24;
  } else if (str.size() == 20) {
    ok = std::sscanf(str.c_str(), "%4d-%2d-%2dT%2d:%2d:%2dZ%n", &y, &mo, &d, &h, &mi, &s, &n) ==
             6 && n == 20;
  }
  if (!ok) return std::nullopt;
  const chr::year_month_day ymd{chr::year{y}, chr::month{static_cast<unsigned>(mo)},
                                chr::day{static_cast<unsigned>(d)}};
  if (!ymd.ok() || h > 23 || mi > 59 || s > 60 || ms < 0 || h < 0 || mi < 0 || s < 0) {
    return std::nullopt;
  }
  const auto t = chr::sys_days{ymd} + chr::hours{h} + chr::minutes{mi} + chr::seconds{s} +
                 chr::milliseconds{ms};
  return chr::duration_cast<chr::milliseconds>(t.time_since_epoch()).count();
}

}  // namespace hydro::time_text
