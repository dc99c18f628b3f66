// The commands that ask hydrod to act: dose, pause, resume, alarms,
// calibrate, reload. Each range is the daemon's (the one operator-command
// table, common/operator_commands.hpp): hydrod refuses and says why.
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <ostream>

#include "commands.hpp"

namespace hydro::cli {

using nlohmann::json;

int cmd_dose(const Args& args, Context& ctx) {
  std::string pump, amount;
  bool as_json = false;
  auto cli =
      command_parser("dose PUMP AMOUNT",
                     "Runs one pump once. The dose obeys the same per-dose and per-day caps,\n"
                     "lockouts and sequencing as automatic doses; hydrod says which one\n"
                     "refused it (exit 1).");
  cli.positional("PUMP", pump_list(), pump).required();
  cli.positional("AMOUNT",
                 "a time (500ms, 1.5s) or a volume (5ml), converted with\n"
                 "the pump's calibration",
                 amount)
      .required();
  cli.flag("--json", "the daemon's reply as is", as_json);
  if (!parse_args(cli, args, ctx)) return kOk;
  if (const auto pumps = pump_names(); std::find(pumps.begin(), pumps.end(), pump) == pumps.end()) {
    throw UsageError("unknown pump '" + pump + "' (expected " + pump_list() + ")");
  }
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
  if (print_json(r, as_json, ctx)) return kOk;
  ctx.out << "dose " << field(r, "dose_id").dump() << ": " << r.value("pump", pump) << ' '
          << fixed_text(field(r, "pulse_ms"), 0) << " ms (" << fixed_text(field(r, "volume_ml"), 2)
          << " ml) queued\n";
  return kOk;
}

namespace {

int pause_or_resume(const char* cmd, const Args& args, Context& ctx) {
  auto cli =
      command_parser("pause | hydroctl resume",
                     "pause stops automatic dosing and filling (a running pulse is stopped) but\n"
                     "keeps measuring, recording and alarming; manual doses stay possible.\n"
                     "resume restarts the control cycle.");
  bool as_json = false;
  cli.flag("--json", "the daemon's reply as is", as_json);
  if (!parse_args(cli, args, ctx)) return kOk;
  const json r = call(ctx, {{"cmd", cmd}});
  if (print_json(r, as_json, ctx)) return kOk;
  ctx.out << (field(r, "paused") == true
                  ? "paused: automatic dosing and filling stopped; measuring continues\n"
                  : "resumed: automatic control running\n");
  return kOk;
}

void print_points(const json& points, std::ostream& o, const char* indent) {
  if (!points.is_array() || points.empty()) {
    o << indent << "(none)\n";
    return;
  }
  for (const auto& p : points) {
    o << indent << "value " << fixed_text(field(p, "value"), 2) << "  adc "
      << fixed_text(field(p, "adc"), 0) << "  " << fixed_text(field(p, "volts"), 3) << " V\n";
  }
}

}  // namespace

int cmd_pause(const Args& args, Context& ctx) { return pause_or_resume("pause", args, ctx); }
int cmd_resume(const Args& args, Context& ctx) { return pause_or_resume("resume", args, ctx); }

int cmd_alarms(const Args& args, Context& ctx) {
  bool as_json = false;
  std::string action, id_text;
  auto cli =
      command_parser("alarms [--json] | hydroctl alarms ack ID",
                     "Lists the alarms that are active or not yet acknowledged. 'ack ID'\n"
                     "acknowledges one: it stops being reported as new, but a lockout stays until\n"
                     "its cause is gone. Past alarms: hydroctl history --kinds alarms.");
  cli.flag("--json", "the daemon's reply as is", as_json);
  cli.positional("ack", "acknowledge alarm ID", action);
  cli.positional("ID", "the alarm's id (the list's first column)", id_text);
  if (!parse_args(cli, args, ctx)) return kOk;
  if (!action.empty()) {
    if (action != "ack" || id_text.empty()) throw UsageError("expected 'alarms ack ID'");
    const double id = parse_number(id_text, "alarm ID");
    if (id < 1 || id != std::floor(id)) throw UsageError("alarm ID must be a positive integer");
    const json r = call(ctx, {{"cmd", "ack"}, {"alarm_id", static_cast<std::int64_t>(id)}});
    ctx.out << "alarm " << field(r, "alarm_id").dump() << " acknowledged\n";
    return kOk;
  }
  const json r = call(ctx, {{"cmd", "alarms"}});
  if (print_json(r, as_json, ctx)) return kOk;
  const json& list = field(r, "alarms");
  if (!list.is_array() || list.empty()) {
    ctx.out << "no open alarms\n";
    return kOk;
  }
  ctx.out << std::left << std::setw(6) << "ID" << std::setw(24) << "CODE" << std::setw(10)
          << "STATE" << std::setw(7) << "ACKED" << std::setw(21) << "RAISED"
          << "MESSAGE\n";
  for (const auto& al : list) {
    ctx.out << std::left << std::setw(6) << field(al, "id").dump() << std::setw(24)
            << al.value("code", "?") << std::setw(10)
            << (field(al, "cleared_at").is_string() ? "cleared" : "active") << std::setw(7)
            << (field(al, "acked") == true ? "yes" : "no") << std::setw(21)
            << show_time(field(al, "raised_at")) << al.value("message", "") << '\n';
  }
  return kOk;
}

int cmd_calibrate(const Args& args, Context& ctx) {
  bool as_json = false, save = false, clear = false, show = false;
  std::optional<std::string> point;
  std::string sensor;
  auto cli = command_parser(
      "calibrate ph|tds [--point VALUE | --save | --clear | --show] [--json]",
      "Calibration is a session on the daemon; hydrod measures, you say what the\n"
      "reference solution is:\n"
      "  1. put the probe in a buffer (pH 7.0), wait for the reading to settle\n"
      "  2. hydroctl calibrate ph --point 7.0\n"
      "  3. rinse, repeat with pH 4.0 (and optionally 10.0)\n"
      "  4. hydroctl calibrate ph --save      (checks the slope, then applies and keeps it)\n"
      "TDS takes one point in a standard solution: hydroctl calibrate tds --point 707\n"
      "(ppm), then --save. A point is refused while the reading is still moving or\n"
      "the sensor is faulty.");
  cli.positional("SENSOR", "ph or tds", sensor).required();
  cli.value("--point", "VALUE", "the reference solution the probe is in now", point);
  cli.flag("--save", "check the points, then apply and keep the calibration", save);
  cli.flag("--clear", "drop the pending points", clear);
  cli.flag("--show",
           "the live raw value, the pending points and the calibration\n"
           "in force (the default)",
           show);
  cli.flag("--json", "the daemon's reply as is", as_json);
  if (!parse_args(cli, args, ctx)) return kOk;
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
  if (print_json(r, as_json, ctx)) return kOk;
  const json& raw = field(r, "raw");
  ctx.out << sensor << " probe: live adc " << fixed_text(field(raw, "adc"), 0) << ", "
          << fixed_text(field(raw, "volts"), 3) << " V\n";
  ctx.out << "pending points:\n";
  print_points(field(r, "pending"), ctx.out, "  ");
  const json& active = field(r, "active");
  ctx.out << "in force ("
          << (field(active, "source").is_string() ? field(active, "source").get<std::string>()
                                                  : "?");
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

int cmd_reload(const Args& args, Context& ctx) {
  auto cli =
      command_parser("reload",
                     "Asks hydrod to re-read its config file. An invalid file changes nothing;\n"
                     "every problem is printed and the exit code is 1.");
  bool as_json = false;
  cli.flag("--json", "the daemon's reply as is", as_json);
  if (!parse_args(cli, args, ctx)) return kOk;
  const json r = call(ctx, {{"cmd", "reload"}});
  if (print_json(r, as_json, ctx)) return kOk;
  ctx.out << "config reloaded\n";
  return kOk;
}

}  // namespace hydro::cli
