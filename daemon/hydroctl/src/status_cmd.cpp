// `hydroctl status`: the daemon's state object as a grower reads it, once or
// refreshed (--watch).
#include <iomanip>
#include <iostream>
#include <sstream>
#include <thread>

#include "commands.hpp"
#include "hydro/cli/cli.hpp"
#include "hydro/cli/client.hpp"
#include "instance.hpp"

namespace hydro::cli {

using nlohmann::json;

namespace {

constexpr double kStaleAfterS = 30.0;

// The pumps now and today's totals, a line each.
void print_pumps(const json& s, std::ostream& o) {
  const json& pumps = field(s, "pumps");
  const auto names = pump_names();
  o << "Pumps    ";
  for (const auto& p : names) {
    const json& st = field(pumps, p.c_str());
    o << (p == names.front() ? " " : "  ") << p << ' ';
    if (field(st, "on") == true) {
      o << "ON";
      if (field(st, "remaining_ms").is_number()) {
        o << " (" << seconds_text(field(st, "remaining_ms").get<double>() / 1000.0) << " left)";
      }
    } else {
      o << "off";
    }
  }
  o << '\n';

  const json& today = field(s, "today");
  o << "Today    ";
  for (const auto& p : names) {
    const json& t = field(today, p.c_str());
    o << (p == names.front() ? " " : "  ") << p << ' ' << fixed_text(field(t, "ml"), 1) << " ml ("
      << fixed_text(field(t, "ms"), 0) << " ms)";
  }
  o << '\n';
}

void print_alarms_and_link(const json& s, std::ostream& o) {
  const json& alarms = field(s, "alarms");
  o << "\nAlarms";
  if (!alarms.is_array() || alarms.empty()) {
    o << "    none\n";
  } else {
    o << (field(s, "alarm_active") == true ? "    ACTIVE\n" : "    (acknowledged)\n");
    for (const auto& a : alarms) {
      o << "  #" << field(a, "id").dump() << ' ' << a.value("code", "?") << ": "
        << a.value("message", "") << " (raised " << show_time(field(a, "raised_at"))
        << (field(a, "acked") == true ? ", acknowledged" : ", not acknowledged") << ")\n";
    }
  }

  const json& link = field(s, "link");
  o << "\nLink      " << (field(link, "up") == true ? "up" : "DOWN");
  if (field(link, "port").is_string()) o << " on " << field(link, "port").get<std::string>();
  o << "\n         ";
  for (const char* k : {"crc_errors", "naks", "retransmits", "timeouts", "reconnects"}) {
    o << ' ' << k << ' ' << (field(link, k).is_number() ? field(link, k).dump() : "-");
  }
  o << '\n';
}

void print_status(const json& s, std::ostream& o) {
  o << "hydrod " << show_time(field(s, "time"));
  if (field(s, "paused") == true) o << "   PAUSED (no automatic dosing or filling)";
  o << "\n\n";

  const json& age = field(s, "readings_age_s");
  o << "Readings";
  if (age.is_number()) {
    o << " (" << seconds_text(age.get<double>()) << " ago"
      << (age.get<double>() > kStaleAfterS ? ", STALE" : "") << ")";
  } else {
    o << " (none yet)";
  }
  o << '\n';
  const auto reading = [&](const char* label, const char* key, int decimals, const char* unit) {
    const json& v = field(s, key);
    const std::string suffix = v.is_number() ? unit : "(unknown or sensor fault)";
    o << "  " << std::left << std::setw(13) << label << std::right << std::setw(8)
      << (v.is_number() ? fixed_text(v, decimals) : "-") << (suffix.empty() ? "" : " ") << suffix
      << '\n';
  };
  reading("pH", "ph", 2, "");
  reading("TDS", "tds_ppm", 0, "ppm");
  reading("EC", "ec_ms_cm", 2, "mS/cm");
  reading("temperature", "temperature_c", 1, "\u00b0C");
  reading("volume", "volume_l", 1, "L");

  const json& cycle = field(s, "cycle");
  o << "\nCycle     "
    << (field(cycle, "state").is_string() ? field(cycle, "state").get<std::string>() : "?");
  const json& next = field(cycle, "next_step_in_s");
  if (next.is_number()) {
    o << ", next step in " << seconds_text(next.get<double>());
  } else {
    o << ", waiting for the next reading or event";
  }
  o << '\n';

  print_pumps(s, o);

  print_grower(s, o);
  print_bottles(s, o);
  print_adaptive(s, o);

  print_alarms_and_link(s, o);
}

}  // namespace

// `status --all`: one line per hydrod on the machine.
int print_all(bool as_json, Context& ctx) {
  auto rows = json::array();
  for (const auto& d : known_daemons(ctx)) {
    Context one = ctx;
    one.socket_path = d.socket;
    one.timeout = std::min(ctx.timeout, std::chrono::milliseconds(3000));
    json row = {{"unit", d.unit}, {"socket", d.socket}};
    try {
      row["status"] = call(one, {{"cmd", "status"}});
    } catch (const std::exception& e) {  // Unreachable, ProtocolError, Refused
      row["error"] = e.what();
    }
    rows.push_back(std::move(row));
  }
  if (print_json(rows, as_json, ctx)) return kOk;
  if (rows.empty()) {
    ctx.out << "no hydrod here: no config in " << ctx.config_dir << ", no socket under "
            << ctx.runtime_dir << "\n";
    return kOk;
  }
  ctx.out << std::left << std::setw(20) << "UNIT" << std::right << std::setw(6) << "pH"
          << std::setw(7) << "ppm" << std::setw(7) << "L" << "  " << std::left << std::setw(14)
          << "CYCLE" << std::setw(7) << "ALARMS" << "LINK\n";
  for (const auto& r : rows) {
    ctx.out << std::left << std::setw(20) << r["unit"].get<std::string>();
    if (!r.contains("status")) {
      ctx.out << "not answering: " << r["error"].get<std::string>() << "\n";
      continue;
    }
    const json& s = r["status"];
    const json& alarms = field(s, "alarms");
    const json& state = field(field(s, "cycle"), "state");
    const std::string cycle = field(s, "paused") == true ? "paused"
                              : state.is_string()        ? state.get<std::string>()
                                                         : "-";
    ctx.out << std::right << std::setw(6) << fixed_text(field(s, "ph"), 2) << std::setw(7)
            << fixed_text(field(s, "tds_ppm"), 0) << std::setw(7)
            << fixed_text(field(s, "volume_l"), 1) << "  " << std::left << std::setw(14) << cycle
            << std::setw(7) << (alarms.is_array() ? std::to_string(alarms.size()) : "-")
            << (field(field(s, "link"), "up") == true ? "up" : "DOWN") << "\n";
  }
  return kOk;
}

int cmd_status(const Args& args, Context& ctx) {
  bool as_json = false;
  bool all = false;
  std::optional<double> every_s;
  std::optional<long> count;
  auto cli = command_parser(
      "status [--json] [--watch [SECONDS]] [--count N] | hydroctl status --all [--json]",
      "Shows the readings with their age, the pumps, the control cycle and the time\n"
      "to its next step, today's dose totals, open alarms and the serial link's health.");
  cli.flag("--json", "print the daemon's state object (docs/socket.md) as is", as_json);
  cli.optional_value("--watch", "SECONDS",
                     "refresh every SECONDS (default 2) until Ctrl-C; keeps\n"
                     "retrying while hydrod is unreachable",
                     [&every_s](const std::string& v) {
                       every_s = v.empty() ? 2.0 : parse_number(v, "--watch SECONDS");
                       if (!(*every_s >= 0.1 && *every_s <= 3600))
                         throw UsageError("--watch SECONDS must be in 0.1..3600");
                     });
  cli.value("--count", "N", "with --watch: stop after N refreshes", [&count](const std::string& v) {
    count = std::lround(parse_number(v, "--count"));
    if (*count < 1) throw UsageError("--count must be at least 1");
  });
  cli.flag("--all", "one line for every hydrod on this machine (hydrod and each\n"
                    "hydrod@NAME, from /etc/hydroctl and /run/hydroctl)", all);
  if (!parse_args(cli, args, ctx)) return kOk;
  if (all) {
    if (every_s || count) throw UsageError("--all does not take --watch or --count");
    return print_all(as_json, ctx);
  }
  if (!every_s) {
    if (count) throw UsageError("--count needs --watch");
    const json s = call(ctx, {{"cmd", "status"}});
    if (as_json) {
      ctx.out << s.dump(2) << '\n';
    } else {
      print_status(s, ctx.out);
    }
    return kOk;
  }
  for (long i = 0; !count || i < *count; ++i) {
    if (i > 0) ctx.sleep(std::chrono::milliseconds(std::llround(*every_s * 1000)));
    std::ostringstream frame;
    try {
      const json s = call(ctx, {{"cmd", "status"}});
      if (as_json) {
        frame << s.dump() << '\n';
      } else {
        print_status(s, frame);
      }
    } catch (const Unreachable& e) {
      // The demo starts hydroctl beside a daemon that is still starting.
      frame << "hydroctl: " << e.what() << "; retrying\n";
    } catch (const ProtocolError& e) {
      frame << "hydroctl: " << e.what() << "; retrying\n";
    }
    if (ctx.out_is_tty && !as_json) {
      ctx.out << "\x1b[H\x1b[2J"
              << "every " << seconds_text(*every_s) << ", Ctrl-C to stop\n\n";
    }
    ctx.out << frame.str() << std::flush;
  }
  return kOk;
}

}  // namespace hydro::cli
