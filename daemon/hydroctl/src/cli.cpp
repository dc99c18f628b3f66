#include "hydro/cli/cli.hpp"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>

#include "commands.hpp"
#include "flash_cmd.hpp"
#include "config_check.hpp"
#include "instance.hpp"
#include "hydro/config/hydrod.hpp"
#include "hydro/cli/client.hpp"
#include "hydro/cli/fis_cmd.hpp"
#include "hydro/history/time.hpp"
#include "hydro/link/serial_port.hpp"

namespace hydro::cli {

using nlohmann::json;

// ---------------------------------------------------------------- helpers

bool ArgList::flag(std::string_view name) {
  const auto it = std::find(args_.begin(), args_.end(), name);
  if (it == args_.end()) return false;
  args_.erase(it);
  return true;
}

std::optional<std::string> ArgList::value(std::string_view name) {
  const std::string prefix = std::string(name) + "=";
  for (auto it = args_.begin(); it != args_.end(); ++it) {
    if (it->rfind(prefix, 0) == 0) {
      std::string v = it->substr(prefix.size());
      args_.erase(it);
      return v;
    }
    if (*it == name) {
      if (it + 1 == args_.end()) throw UsageError(std::string(name) + " needs a value");
      std::string v = *(it + 1);
      args_.erase(it, it + 2);
      return v;
    }
  }
  return std::nullopt;
}

std::optional<std::optional<double>> ArgList::optional_number(std::string_view name) {
  const auto it = std::find(args_.begin(), args_.end(), name);
  if (it == args_.end()) return std::nullopt;
  const auto next = it + 1;
  if (next != args_.end()) {
    char* end = nullptr;
    const double v = std::strtod(next->c_str(), &end);
    if (!next->empty() && end != nullptr && *end == '\0') {
      args_.erase(it, it + 2);
      return std::optional<double>(v);
    }
  }
  args_.erase(it);
  return std::optional<double>();
}

std::vector<std::string> ArgList::positionals(std::size_t min, std::size_t max) {
  for (const auto& a : args_) {
    if (a.size() > 1 && a[0] == '-' && !std::isdigit(static_cast<unsigned char>(a[1]))) {
      throw UsageError("unknown option '" + a + "'");
    }
  }
  if (args_.size() < min) throw UsageError("missing argument");
  if (args_.size() > max) throw UsageError("unexpected argument '" + args_[max] + "'");
  return args_;
}

double parse_number(const std::string& text, const std::string& what) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end == nullptr || *end != '\0' || !std::isfinite(v)) {
    throw UsageError(what + " must be a number, not '" + text + "'");
  }
  return v;
}

json call(Context& ctx, json request) {
  Client client(ctx.socket_path, ctx.timeout);
  json reply = client.request(std::move(request));
  if (reply["ok"].get<bool>()) return reply["result"];
  const json& e = reply["error"];
  std::vector<std::string> details;
  if (e.contains("details") && e["details"].is_array()) {
    for (const auto& d : e["details"]) details.push_back(d.is_string() ? d.get<std::string>() : d.dump());
  }
  throw Refused(e.value("code", "internal"), e.value("message", "(no message)"),
                std::move(details));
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

std::optional<std::int64_t> parse_time_arg(const std::string& text, std::int64_t now_ms) {
  // No history reaches beyond year 10000 either way; larger numbers ("1e300s")
  // would not fit the int64 milliseconds (llround is unspecified there, and
  // now - that overflows).
  constexpr double kMaxSeconds = 253'402'300'800.0;
  if (text == "now") return now_ms;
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
    static const std::map<std::string, double> kUnits = {
        {"s", 1}, {"m", 60}, {"min", 60}, {"h", 3600}, {"d", 86400}, {"w", 604800}};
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
  std::tm tm{};
  tm.tm_year = y - 1900;
  tm.tm_mon = mo - 1;
  tm.tm_mday = d;
  tm.tm_hour = h;
  tm.tm_min = mi;
  tm.tm_sec = sec;
  if (rest.empty()) {  // local time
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
    offset_s = (rest[0] == '-' ? -1 : 1) * (oh * 3600 + om * 60);
  }
  return (static_cast<std::int64_t>(timegm(&tm)) - offset_s) * 1000;
}

namespace {

// ---------------------------------------------------------------- help

constexpr const char* kMainHelp =
    "usage: hydroctl [-i NAME | --socket PATH] [--timeout SECONDS] <command> [options]\n"
    "\n"
    "Talk to hydrod, the hydroponic rack controller, over its control socket.\n"
    "\n"
    "commands:\n"
    "  status [--json] [--watch [S]]   readings, pumps, cycle, today's doses, alarms, link\n"
    "  history [--since T] [--csv|--svg FILE|--json] [--db FILE]   what happened (readings,\n"
    "                                  doses, ...); --db reads a copied database offline\n"
    "  dose PUMP AMOUNT                manual dose, e.g. 'dose ph_up 500ms', 'dose ab_mix 5ml'\n"
    "  pause | resume                  stop / restart automatic dosing and filling\n"
    "  alarms [ack ID]                 list alarms, acknowledge one\n"
    "  calibrate ph|tds [--point V | --save | --clear]   probe calibration\n"
    "  reload                          re-read hydrod's config file (like SIGHUP)\n"
    "  tune reset [PUMP] [--refill|--bottle]   forget the learned reservoir response\n"
    "  profile list|show NAME|set NAME [--stage S]|clear   crop profiles and the band\n"
    "  config check FILE               validate a hydrod config file (offline)\n"
    "  ports [--json]                  serial ports, their USB ids and which hydrod uses\n"
    "                                  each (from the configs in /etc/hydroctl; offline)\n"
    "  flash [--port P] [--active-low] [--dry-run]   write the firmware to the Mega\n"
    "  fis eval|surface|terms          evaluate and plot the fuzzy controller (offline)\n"
    "\n"
    "global options:\n"
    "  --socket PATH    hydrod's control socket (default $HYDROCTL_SOCKET, else\n"
    "                   /run/hydroctl/hydrod.sock)\n"
    "  -i, --instance NAME   talk to hydrod@NAME, one hydrod per reservoir: its\n"
    "                   socket /run/hydroctl/NAME/hydrod.sock (default\n"
    "                   $HYDROCTL_INSTANCE, which beats $HYDROCTL_SOCKET)\n"
    "  --timeout S      seconds to wait for a reply (default 10)\n"
    "\n"
    "exit codes:\n"
    "  0  ok\n"
    "  1  hydrod refused the request, or the command failed\n"
    "  2  usage error (bad command line)\n"
    "  3  hydrod unreachable (not running, wrong socket, no permission)\n"
    "\n"
    "Run 'hydroctl <command> --help' for the options of a command.\n";

constexpr const char* kDoseHelp =
    "usage: hydroctl dose PUMP AMOUNT\n"
    "\n"
    "Runs one pump once. PUMP is ph_up, ph_down, ab_mix or water. AMOUNT is a\n"
    "time (500ms, 1.5s) or a volume (5ml), converted with the pump's calibration.\n"
    "The dose obeys the same per-dose and per-day caps, lockouts and sequencing as\n"
    "automatic doses; hydrod says which one refused it (exit 1).\n";

constexpr const char* kPauseHelp =
    "usage: hydroctl pause | hydroctl resume\n"
    "\n"
    "pause stops automatic dosing and filling (a running pulse is stopped) but\n"
    "keeps measuring, recording and alarming; manual doses stay possible.\n"
    "resume restarts the control cycle.\n";

constexpr const char* kAlarmsHelp =
    "usage: hydroctl alarms [--json]\n"
    "       hydroctl alarms ack ID\n"
    "\n"
    "Lists the alarms that are active or not yet acknowledged. 'ack ID'\n"
    "acknowledges one: it stops being reported as new, but a lockout stays until\n"
    "its cause is gone. Past alarms: hydroctl history --kinds alarms.\n";

constexpr const char* kCalibrateHelp =
    "usage: hydroctl calibrate ph|tds [--point VALUE | --save | --clear | --show] [--json]\n"
    "\n"
    "Calibration is a session on the daemon; hydrod measures, you say what the\n"
    "reference solution is:\n"
    "  1. put the probe in a buffer (pH 7.0), wait for the reading to settle\n"
    "  2. hydroctl calibrate ph --point 7.0\n"
    "  3. rinse, repeat with pH 4.0 (and optionally 10.0)\n"
    "  4. hydroctl calibrate ph --save      (checks the slope, then applies and keeps it)\n"
    "TDS takes one point in a standard solution: hydroctl calibrate tds --point 707\n"
    "(ppm), then --save. --clear drops the pending points; --show (the default)\n"
    "prints the live raw value, the pending points and the calibration in force.\n"
    "A point is refused while the reading is still moving or the sensor is faulty.\n";

constexpr const char* kReloadHelp =
    "usage: hydroctl reload\n"
    "\n"
    "Asks hydrod to re-read its config file. An invalid file changes nothing;\n"
    "every problem is printed and the exit code is 1.\n";

constexpr const char* kConfigHelp =
    "usage: hydroctl [-i NAME] config check FILE\n"
    "\n"
    "Validates a whole hydrod config file without a daemon: every section, every\n"
    "error with its JSON path. Exit 0 when hydrod would accept it, 1 otherwise.\n"
    "As hydrod@NAME runs it (mqtt.device_id defaults to NAME) when -i NAME says\n"
    "so, or FILE is /etc/hydroctl/NAME.json, or $HYDROCTL_INSTANCE is NAME.\n";

constexpr const char* kPortsHelp =
    "usage: hydroctl ports [--json]\n"
    "\n"
    "Lists the serial ports of this machine with USB vendor:product ids, serial\n"
    "numbers and /dev/serial/by-id names, to fill in the config's \"serial\" section,\n"
    "and which daemon's config names each: hydrod (/etc/hydroctl/hydroctl.json) or\n"
    "hydrod@NAME (/etc/hydroctl/NAME.json). Configs it cannot read (0640, group\n"
    "hydroctl) or whose port is absent are listed after the table.\n";


int cmd_dose(ArgList& a, Context& ctx) {
  if (wants_help(a)) {
    ctx.out << kDoseHelp;
    return kOk;
  }
  const auto pos = a.positionals(2, 2);
  const std::string& pump = pos[0];
  if (const auto pumps = pump_names(); std::find(pumps.begin(), pumps.end(), pump) == pumps.end()) {
    throw UsageError("unknown pump '" + pump + "' (expected " + pump_list() + ")");
  }
  const std::string& amount = pos[1];
  char* end = nullptr;
  const double v = std::strtod(amount.c_str(), &end);
  const std::string unit = end ? end : "";
  if (end == amount.c_str() || !std::isfinite(v) || v <= 0) {
    throw UsageError("AMOUNT must be a positive number with a unit (500ms, 1.5s, 5ml), not '" +
                     amount + "'");
  }
  json req = {{"cmd", "dose"}, {"pump", pump}};
  if (unit == "ms" || unit == "s") {
    // The range is the daemon's (the one command table): it refuses and
    // says why.
    req["ms"] = std::llround(unit == "s" ? v * 1000 : v);
  } else if (unit == "ml" || unit == "mL") {
    req["ml"] = v;
  } else {
    throw UsageError("AMOUNT needs a unit: ms, s or ml (e.g. 500ms, 5ml), not '" + amount + "'");
  }
  const json r = call(ctx, req);
  ctx.out << "dose " << field(r, "dose_id").dump() << ": " << r.value("pump", pump) << ' '
          << fixed_text(field(r, "pulse_ms"), 0) << " ms (" << fixed_text(field(r, "volume_ml"), 2)
          << " ml) queued\n";
  return kOk;
}

int cmd_pause_resume(const std::string& cmd, ArgList& a, Context& ctx) {
  if (wants_help(a)) {
    ctx.out << kPauseHelp;
    return kOk;
  }
  a.positionals(0, 0);
  const json r = call(ctx, {{"cmd", cmd}});
  ctx.out << (field(r, "paused") == true
                  ? "paused: automatic dosing and filling stopped; measuring continues\n"
                  : "resumed: automatic control running\n");
  return kOk;
}

int cmd_alarms(ArgList& a, Context& ctx) {
  if (wants_help(a)) {
    ctx.out << kAlarmsHelp;
    return kOk;
  }
  const bool as_json = a.flag("--json");
  const auto pos = a.positionals(0, 2);
  if (!pos.empty()) {
    if (pos[0] != "ack" || pos.size() != 2) throw UsageError("expected 'alarms ack ID'");
    const double id = parse_number(pos[1], "alarm ID");
    if (id < 1 || id != std::floor(id)) throw UsageError("alarm ID must be a positive integer");
    const json r = call(ctx, {{"cmd", "ack"}, {"alarm_id", static_cast<std::int64_t>(id)}});
    ctx.out << "alarm " << field(r, "alarm_id").dump() << " acknowledged\n";
    return kOk;
  }
  const json r = call(ctx, {{"cmd", "alarms"}});
  if (as_json) {
    ctx.out << r.dump(2) << '\n';
    return kOk;
  }
  const json& list = field(r, "alarms");
  if (!list.is_array() || list.empty()) {
    ctx.out << "no open alarms\n";
    return kOk;
  }
  ctx.out << std::left << std::setw(6) << "ID" << std::setw(24) << "CODE" << std::setw(10)
          << "STATE" << std::setw(7) << "ACKED" << std::setw(21) << "RAISED" << "MESSAGE\n";
  for (const auto& al : list) {
    ctx.out << std::left << std::setw(6) << field(al, "id").dump() << std::setw(24)
            << al.value("code", "?") << std::setw(10)
            << (field(al, "cleared_at").is_string() ? "cleared" : "active") << std::setw(7)
            << (field(al, "acked") == true ? "yes" : "no") << std::setw(21)
            << show_time(field(al, "raised_at")) << al.value("message", "") << '\n';
  }
  return kOk;
}

void print_points(const json& points, std::ostream& o, const char* indent) {
  if (!points.is_array() || points.empty()) {
    o << indent << "(none)\n";
    return;
  }
  for (const auto& p : points) {
    o << indent << "value " << fixed_text(field(p, "value"), 2) << "  adc " << fixed_text(field(p, "adc"), 0)
      << "  " << fixed_text(field(p, "volts"), 3) << " V\n";
  }
}

int cmd_calibrate(ArgList& a, Context& ctx) {
  if (wants_help(a)) {
    ctx.out << kCalibrateHelp;
    return kOk;
  }
  const bool as_json = a.flag("--json");
  const auto point = a.value("--point");
  const bool save = a.flag("--save"), clear = a.flag("--clear"), show = a.flag("--show");
  const auto pos = a.positionals(1, 1);
  const std::string& sensor = pos[0];
  if (sensor != "ph" && sensor != "tds") {
    throw UsageError("sensor must be ph or tds, not '" + sensor + "'");
  }
  if (int(point.has_value()) + int(save) + int(clear) + int(show) > 1) {
    throw UsageError("give one of --point, --save, --clear, --show");
  }
  json req = {{"cmd", "calibrate"}, {"sensor", sensor}};
  if (point) {
    req["action"] = "point";
    req["value"] = parse_number(*point, "--point");
  } else {
    req["action"] = save ? "save" : clear ? "clear" : "show";
  }
  const json r = call(ctx, req);
  if (as_json) {
    ctx.out << r.dump(2) << '\n';
    return kOk;
  }
  const json& raw = field(r, "raw");
  ctx.out << sensor << " probe: live adc " << fixed_text(field(raw, "adc"), 0) << ", "
          << fixed_text(field(raw, "volts"), 3) << " V\n";
  ctx.out << "pending points:\n";
  print_points(field(r, "pending"), ctx.out, "  ");
  const json& active = field(r, "active");
  ctx.out << "in force (" << (field(active, "source").is_string() ? field(active, "source").get<std::string>() : "?");
  if (field(active, "saved_at").is_string()) ctx.out << ", saved " << show_time(active["saved_at"]);
  ctx.out << "):\n";
  print_points(field(active, "points"), ctx.out, "  ");
  if (field(active, "slope_mv_per_ph").is_number()) {
    ctx.out << "  slope " << fixed_text(active["slope_mv_per_ph"], 1) << " mV/pH\n";
  }
  if (field(active, "k").is_number()) ctx.out << "  K " << fixed_text(active["k"], 3) << '\n';
  if (req["action"] == "point" && sensor == "ph" && field(r, "pending").size() < 2) {
    ctx.out << "next: a second buffer, then 'hydroctl calibrate ph --save'\n";
  }
  return kOk;
}

int cmd_reload(ArgList& a, Context& ctx) {
  if (wants_help(a)) {
    ctx.out << kReloadHelp;
    return kOk;
  }
  a.positionals(0, 0);
  call(ctx, {{"cmd", "reload"}});
  ctx.out << "config reloaded\n";
  return kOk;
}

int cmd_config(ArgList& a, Context& ctx) {
  if (wants_help(a)) {
    ctx.out << kConfigHelp;
    return kOk;
  }
  const auto pos = a.positionals(2, 2);
  if (pos[0] != "check") throw UsageError("unknown config command '" + pos[0] + "' (expected check)");
  return check_config_file(pos[1], ctx);
}

std::string hex4(std::optional<std::uint16_t> v) {
  if (!v) return "----";
  std::ostringstream o;
  o << std::hex << std::setw(4) << std::setfill('0') << *v;
  return o.str();
}

int cmd_ports(ArgList& a, Context& ctx) {
  if (wants_help(a)) {
    ctx.out << kPortsHelp;
    return kOk;
  }
  const bool as_json = a.flag("--json");
  a.positionals(0, 0);
  const auto ports = link::list_ports();
  const auto daemons = configured_daemons(ctx.config_dir);
  if (as_json) {
    json j = json::array();
    for (const auto& p : ports) {
      json port = p.to_json();
      port["used_by"] = users_of(p, daemons);
      j.push_back(std::move(port));
    }
    ctx.out << j.dump(2) << '\n';
    return kOk;
  }
  if (ports.empty()) {
    ctx.out << "no serial ports found (is the Mega plugged in? for mega-sim use its --pty path)\n";
    print_unmatched(ports, daemons, ctx.out);
    return kOk;
  }
  ctx.out << std::left << std::setw(16) << "PORT" << std::setw(11) << "VID:PID" << std::setw(22)
          << "SERIAL" << "DESCRIPTION\n";
  for (const auto& p : ports) {
    ctx.out << std::left << std::setw(16) << p.path << std::setw(11)
            << (hex4(p.usb_vid) + ":" + hex4(p.usb_pid)) << std::setw(22)
            << (p.serial.empty() ? "-" : p.serial) << p.description << '\n';
    if (!p.by_id.empty()) ctx.out << "  by-id: " << p.by_id << '\n';
    for (const auto& unit : users_of(p, daemons)) ctx.out << "  used by: " << unit << '\n';
  }
  print_unmatched(ports, daemons, ctx.out);
  return kOk;
}

}  // namespace

// ---------------------------------------------------------------- dispatch

namespace {

// Applies one --socket or --timeout found in `a`; false when there is none.
bool take_globals(ArgList& a, Context& ctx) {
  if (take_instance(a, ctx)) return true;
  if (auto s = a.value("--socket")) {
    if (s->empty()) throw UsageError("--socket needs a path");
    ctx.socket_path = *s;
    return true;
  }
  if (auto t = a.value("--timeout")) {
    const double secs = parse_number(*t, "--timeout");
    if (!(secs > 0 && secs <= 3600)) throw UsageError("--timeout must be in (0, 3600] seconds");
    ctx.timeout = std::chrono::milliseconds(std::llround(secs * 1000));
    return true;
  }
  return false;
}

}  // namespace

int run(const std::vector<std::string>& argv, Context& ctx) {
  std::vector<std::string> args = argv;
  std::string cmd;
  try {
    use_instance_from_environment(ctx);
    // Global options before the command; after it they are taken too
    // (except for `fis`, whose options are its own).
    while (!args.empty() && (args[0].rfind("--", 0) == 0 || args[0].rfind("-i", 0) == 0) &&
           args[0] != "--help") {
      // Only the option and its value: what follows belongs to the command.
      const std::size_t before = std::min<std::size_t>(args.size(), 2);
      ArgList g({args.begin(), args.begin() + static_cast<std::ptrdiff_t>(before)});
      if (!take_globals(g, ctx)) throw UsageError("unknown global option '" + args[0] + "'");
      args.erase(args.begin(), args.begin() + static_cast<std::ptrdiff_t>(before - g.size()));
    }
    if (args.empty()) {
      ctx.err << kMainHelp;
      return kUsage;
    }
    cmd = args[0];
    args.erase(args.begin());
    if (cmd == "--help" || cmd == "-h" || cmd == "help") {
      if (!args.empty()) return run({args[0], "--help"}, ctx);
      ctx.out << kMainHelp;
      return kOk;
    }
    if (cmd == "fis") return fis::cli_main(args, ctx.in, ctx.out, ctx.err);
    ArgList a(args);
    while (take_globals(a, ctx)) {
    }
    if (cmd == "status") return cmd_status(a, ctx);
    if (cmd == "history") {
      if (wants_help(a)) {
        ctx.out << kHistoryHelp;
        return kOk;
      }
      return cmd_history(a, ctx);
    }
    if (cmd == "dose") return cmd_dose(a, ctx);
    if (cmd == "pause" || cmd == "resume") return cmd_pause_resume(cmd, a, ctx);
    if (cmd == "alarms") return cmd_alarms(a, ctx);
    if (cmd == "calibrate") return cmd_calibrate(a, ctx);
    if (cmd == "reload") return cmd_reload(a, ctx);
    if (cmd == "tune") {
      if (wants_help(a)) {
        ctx.out << kTuneHelp;
        return kOk;
      }
      return cmd_tune(a, ctx);
    }
    if (cmd == "profile") {
      if (wants_help(a)) {
        ctx.out << kProfileHelp;
        return kOk;
      }
      return cmd_profile(a, ctx);
    }
    if (cmd == "config") return cmd_config(a, ctx);
    if (cmd == "ports") return cmd_ports(a, ctx);
    if (cmd == "flash") return cmd_flash(a, ctx);
    throw UsageError("unknown command '" + cmd + "'");
  } catch (const UsageError& e) {
    ctx.err << "hydroctl: " << (cmd.empty() ? "" : cmd + ": ") << e.what() << "\nRun 'hydroctl "
            << (cmd.empty() || cmd.rfind('-', 0) == 0 ? "" : cmd + " ") << "--help' for usage.\n";
    return kUsage;
  } catch (const Unreachable& e) {
    ctx.err << "hydroctl: " << e.what() << '\n';
    return kUnreachable;
  } catch (const Refused& e) {
    ctx.err << "hydroctl: " << cmd << ": hydrod " << (e.code() == "refused" ? "refused" : e.code())
            << ": " << e.what() << '\n';
    for (const auto& d : e.details()) ctx.err << "  " << d << '\n';
    return kFailed;
  } catch (const std::exception& e) {
    ctx.err << "hydroctl: " << (cmd.empty() ? "" : cmd + ": ") << e.what() << '\n';
    return kFailed;
  }
}

}  // namespace hydro::cli
