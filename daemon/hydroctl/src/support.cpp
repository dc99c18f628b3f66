// What hydroctl's commands share: the request to hydrod, numbers and times
// as the operator types and reads them.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <iomanip>
#include <map>
#include <sstream>

#include "commands.hpp"
#include "hydro/cli/client.hpp"
#include "hydro/history/time.hpp"

namespace hydro::cli {

using nlohmann::json;

double parse_number(const std::string& text, const std::string& what) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end == nullptr || *end != '\0' || !std::isfinite(v)) {
    throw UsageError(what + " must be a number, not '" + text + "'");
  }
  return v;
}

json call(Context& ctx, json request, int pass_fd) {
  Client client(ctx.socket_path, ctx.timeout);
  json reply = client.request(std::move(request), pass_fd);
  if (reply["ok"].get<bool>()) return reply["result"];
  const json& e = reply["error"];
  std::vector<std::string> details;
  if (e.contains("details") && e["details"].is_array()) {
    for (const auto& d : e["details"])
      details.push_back(d.is_string() ? d.get<std::string>() : d.dump());
  }
  throw Refused(e.value("code", "internal"), e.value("message", "(no message)"),
                std::move(details));
}

bool print_json(const json& result, bool as_json, Context& ctx) {
  if (as_json) ctx.out << result.dump(2) << '\n';
  return as_json;
}

namespace {

std::string strftime_local(std::int64_t wall_ms, const char* fmt) {
  const std::time_t t = static_cast<std::time_t>(wall_ms / 1000);
  std::tm tm{};
  localtime_r(&t, &tm);
  std::ostringstream o;
  o << std::put_time(&tm, fmt);
  return o.str();
}

}  // namespace

std::string local_clock(std::int64_t wall_ms) { return strftime_local(wall_ms, "%H:%M:%S"); }
std::string local_datetime(std::int64_t wall_ms) {
  return strftime_local(wall_ms, "%Y-%m-%d %H:%M:%S");
}

std::string show_time(const json& iso) {
  if (!iso.is_string()) return "-";
  const auto ms = history::parse_iso8601_utc(iso.get<std::string>());
  return ms ? local_datetime(*ms) : iso.get<std::string>();
}

std::string seconds_text(double s) {
  std::ostringstream o;
  if (s < 0) s = 0;
  if (s < 10) {
    o << std::fixed << std::setprecision(1) << s << " s";
  } else if (s < 120) {
    o << std::lround(s) << " s";
  } else if (s < 7200) {
    const long m = std::lround(s) / 60, r = std::lround(s) % 60;
    o << m << " min";
    if (r != 0) o << ' ' << r << " s";
  } else {
    const long m = std::lround(s / 60);
    o << m / 60 << " h " << m % 60 << " min";
  }
  return o.str();
}

std::optional<std::int64_t> parse_time_arg(const std::string& text, std::int64_t now_ms,
                                           std::string* why) {
  const auto refuse = [&](std::string reason) -> std::optional<std::int64_t> {
    if (why != nullptr) *why = std::move(reason);
    return std::nullopt;
  };
  // No history reaches beyond year 10000 either way; larger numbers ("1e300s")
  // would not fit the int64 milliseconds (llround is unspecified there, and
  // now - that overflows).
  constexpr double kMaxSeconds = 253'402'300'800.0;
  if (text == "now") return now_ms;
  // strtod below would read "0x10h" as 16 hours; no time form has an x.
  if (text.find_first_of("xX") != std::string::npos)
    return refuse("numbers are decimal: \"" + text + "\" looks hexadecimal");
  if (text.size() > 1 && text[0] == '@') {
    char* end = nullptr;
    const double s = std::strtod(text.c_str() + 1, &end);
    if (*end != '\0' || !std::isfinite(s) || std::fabs(s) > kMaxSeconds) return std::nullopt;
    return std::llround(s * 1000);
  }
  // Relative: NUMBER UNIT.
  {
    char* end = nullptr;
    const double n = std::strtod(text.c_str(), &end);
    static const std::map<std::string, double> kUnits = {{"s", 1},    {"m", 60},    {"min", 60},
                                                         {"h", 3600}, {"d", 86400}, {"w", 604800}};
    if (end != text.c_str() && std::isfinite(n) && n >= 0) {
      const auto u = kUnits.find(end);
      if (u != kUnits.end() && n * u->second <= kMaxSeconds)
        return now_ms - std::llround(n * u->second * 1000);
    }
  }
  // ISO-8601: date, optional time, optional zone.
  int y = 0, mo = 0, d = 0, h = 0, mi = 0, sec = 0, consumed = 0;
  if (std::sscanf(text.c_str(), "%4d-%2d-%2d%n", &y, &mo, &d, &consumed) != 3 || consumed != 10) {
    return std::nullopt;
  }
  std::string rest = text.substr(10);
  if (!rest.empty() && (rest[0] == 'T' || rest[0] == ' ')) {
    int n = 0;
    if (std::sscanf(rest.c_str() + 1, "%2d:%2d%n", &h, &mi, &n) != 2 || n != 5) return std::nullopt;
    rest = rest.substr(6);
    if (!rest.empty() && rest[0] == ':') {
      if (std::sscanf(rest.c_str() + 1, "%2d%n", &sec, &n) != 1 || n != 2) return std::nullopt;
      rest = rest.substr(3);
    }
  }
  if (mo < 1 || mo > 12 || d < 1 || d > 31 || h > 23 || mi > 59 || sec > 60) return std::nullopt;
  // mktime and the sum of days below would roll 2024-02-30 over into March.
  if (!std::chrono::year_month_day{std::chrono::year{y}, std::chrono::month{unsigned(mo)},
                                   std::chrono::day{unsigned(d)}}
           .ok())
    return refuse(text.substr(0, 10) + " is not a date (that month has fewer days)");
  if (rest.empty()) {  // local time
    std::tm tm{};
    tm.tm_year = y - 1900;
    tm.tm_mon = mo - 1;
    tm.tm_mday = d;
    tm.tm_hour = h;
    tm.tm_min = mi;
    tm.tm_sec = sec;
    tm.tm_isdst = -1;
    const std::time_t t = std::mktime(&tm);
    if (t == -1) return std::nullopt;
    return static_cast<std::int64_t>(t) * 1000;
  }
  int offset_s = 0;
  if (rest != "Z") {
    int oh = 0, om = 0, n = 0;
    if ((rest[0] != '+' && rest[0] != '-') ||
        std::sscanf(rest.c_str() + 1, "%2d:%2d%n", &oh, &om, &n) != 2 || n != 5 ||
        rest.size() != 6) {
      return std::nullopt;
    }
    // Zones run from -12:00 to +14:00; ISO 8601 allows no more than 23:59.
    if (oh > 18 || om > 59 || (oh == 18 && om > 0))
      return refuse("UTC offset " + rest + " is beyond -18:00..+18:00");
    offset_s = (rest[0] == '-' ? -1 : 1) * (oh * 3600 + om * 60);
  }
  // The civil date in std::chrono, not timegm: a 32-bit time_t (Debian 12's
  // armhf) cannot hold 2038 and later, where timegm returns -1, which would
  // read as 1969-12-31T23:59:59Z.
  const auto day = std::chrono::sys_days{std::chrono::year{y} / std::chrono::month{unsigned(mo)} /
                                         std::chrono::day{1}} +
                   std::chrono::days{d - 1};
  const std::int64_t s = day.time_since_epoch().count() * std::int64_t{86400} + h * 3600 +
                         mi * 60 + sec;
  return (s - offset_s) * 1000;
}

const json& field(const json& obj, const char* key) {
  static const json kNull;
  return obj.is_object() && obj.contains(key) ? obj[key] : kNull;
}

std::string fixed_text(const json& v, int decimals) {
  if (!v.is_number()) return "-";
  std::ostringstream o;
  o << std::fixed << std::setprecision(decimals) << v.get<double>();
  return o.str();
}

}  // namespace hydro::cli
