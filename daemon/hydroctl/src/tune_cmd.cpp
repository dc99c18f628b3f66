// hydroctl tune: what adaptive dosing has learned, and forgetting it.
#include <algorithm>
#include <iomanip>
#include <sstream>

#include "commands.hpp"

namespace hydro::cli {

using nlohmann::json;

int cmd_tune(const Args& args, Context& ctx) {
  bool refill = false, bottle = false;
  std::string action, pump;
  auto cli = command_parser(
      "tune reset [PUMP] [--refill | --bottle]",
      "hydrod learns from every automatic dose how this reservoir responds (pH per\n"
      "ms of pH Up / pH Down, ppm per ms of AB mix) and shapes the next doses with\n"
      "it (docs/control.md, \"Adaptive dosing\"). Tell it when that knowledge is\n"
      "stale, so the next dose of that pump is planned carefully again:\n"
      "  tune reset --refill          the tank was emptied and refilled: every pump\n"
      "  tune reset PUMP --bottle     PUMP's bottle was swapped (ph_up, ph_down, ab_mix)\n"
      "  tune reset [PUMP]            forget it anyway (all pumps without PUMP)\n"
      "'hydroctl status' shows what has been learned.");
  cli.positional("ACTION", "reset, the only one", action).required();
  cli.positional("PUMP", pump_list(true) + " (default: every pump)", pump);
  cli.flag("--refill", "the tank was emptied and refilled", refill);
  cli.flag("--bottle", "PUMP's bottle was swapped", bottle);
  if (!parse_args(cli, args, ctx)) return kOk;
  if (action != "reset")
    throw UsageError("expected 'tune reset [PUMP]', not 'tune " + action + "'");
  if (refill && bottle) throw UsageError("--refill and --bottle exclude each other");
  json req = {{"cmd", "tune_reset"}};
  if (!pump.empty()) {
    if (const auto dosing = pump_names(true);
        std::find(dosing.begin(), dosing.end(), pump) == dosing.end())
      throw UsageError("unknown pump '" + pump + "' (expected " + pump_list(true) + ")");
    if (refill) throw UsageError("--refill resets every pump: leave out PUMP");
    req["pump"] = pump;
  } else if (bottle) {
    throw UsageError("--bottle needs the PUMP whose bottle was swapped");
  }
  if (refill) req["reason"] = "refill";
  if (bottle) req["reason"] = "bottle_swap";
  const json r = call(ctx, req);
  std::string pumps;
  for (const auto& p : r.value("reset", json::array()))
    pumps += (pumps.empty() ? "" : ", ") + p.get<std::string>();
  ctx.out << "learned response reset (" << r.value("reason", "operator request") << "): " << pumps
          << "\n";
  return kOk;
}

namespace {

std::string fixed(const json& v, int decimals) { return fixed_text(v, decimals); }

}  // namespace

void print_adaptive(const json& s, std::ostream& o) {
  const json& ad = s.contains("adaptive") ? s["adaptive"] : json();
  if (!ad.is_object()) return;
  o << "\nAdaptive  " << (ad.value("enabled", false) ? "on" : "off (the paper's doses)") << '\n';
  const json& resp = ad.contains("response") ? ad["response"] : json();
  for (const char* p : {"ph_up", "ph_down", "ab_mix"}) {
    if (!resp.contains(p)) continue;
    const json& r = resp[p];
    const bool ab = std::string(p) == "ab_mix";
    o << "  " << std::left << std::setw(8) << p << std::right << ' '
      << fixed(r.value(ab ? "ppm_per_ms" : "ph_per_ms", json()), ab ? 3 : 5)
      << (ab ? " ppm/ms" : " pH/ms") << " +-" << fixed(r.value("uncertainty_pct", json()), 0)
      << " % at " << (ab ? "" : "pH ") << fixed(r.value("at", json()), ab ? 0 : 2)
      << (ab ? " ppm" : "") << ", " << fixed(r.value("volume_l", json()), 1) << " L ("
      << r.value("doses", 0) << " doses learned)\n";
  }
  // The drift between doses (docs/control.md, "Drift").
  const json& dr = ad.contains("drift") ? ad["drift"] : json();
  if (dr.is_object())
    o << "  drift    " << (dr.value("ph_per_day", 0.0) >= 0 ? "+" : "") << fixed(dr.value("ph_per_day", json()), 2)
      << " pH/day +-" << fixed(dr.value("ph_sd_per_day", json()), 2) << ", TDS "
      << (dr.value("tds_ppm_per_day", 0.0) >= 0 ? "+" : "") << fixed(dr.value("tds_ppm_per_day", json()), 0)
      << " ppm/day +-" << fixed(dr.value("tds_sd_ppm_per_day", json()), 0) << " (over "
      << fixed(dr.value("data_days", json()), 1) << " days of readings)\n";
  const json& l = ad.contains("last_dose") ? ad["last_dose"] : json();
  if (l.is_object()) {
    const bool ab = l.value("pump", "") == "ab_mix";
    const int d = ab ? 0 : 2;
    o << "  last dose " << l.value("pump", "?") << ": FIS said "
      << fixed(l.value("fis_ms", json()), 0) << " ms, model predicts " << (ab ? "TDS " : "pH ")
      << fixed(l.value("predicted", json()), d) << " (" << fixed(l.value("low", json()), d) << "-"
      << fixed(l.value("high", json()), d) << "), sent " << l.value("sent_ms", 0) << " ms"
      << (l.value("far_edge_limited", false) ? " (held back from the far edge)" : "") << '\n';
  }
}

}  // namespace hydro::cli
