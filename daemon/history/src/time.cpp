#include "hydro/history/time.hpp"

#include <chrono>
#include <cstdio>

namespace hydro::history {

namespace chr = std::chrono;

std::string iso8601_utc(std::int64_t wall_ms) {
  const chr::sys_time<chr::milliseconds> t{chr::milliseconds{wall_ms}};
  const auto day = chr::floor<chr::days>(t);
  const chr::year_month_day ymd{day};
  const chr::hh_mm_ss hms{t - day};
  char buf[40];
  std::snprintf(buf, sizeof buf, "%04d-%02u-%02uT%02d:%02d:%02d.%03dZ", int(ymd.year()),
                unsigned(ymd.month()), unsigned(ymd.day()), int(hms.hours().count()),
                int(hms.minutes().count()), int(hms.seconds().count()),
                int(hms.subseconds().count()));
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

}  // namespace hydro::history
