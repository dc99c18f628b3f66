// hydroctl profile, and the grower's lines of `status`: EC beside ppm, the
// crop profile in force and probe health.
#include <iomanip>
#include <sstream>

#include "commands.hpp"
#include "hydro/cli/client.hpp"
#include "hydro/common/json_text.hpp"
#include "hydro/core/profiles.hpp"

namespace hydro::cli {

using nlohmann::json;

namespace {

std::string fixed(const json& v, int decimals) { return fixed_text(v, decimals); }

std::string text(const json& v, const char* fallback = "-") {
  return v.is_string() ? v.get<std::string>() : fallback;
}

void print_profiles(const json& r, std::ostream& o) {
  o << std::left << std::setw(11) << "PROFILE" << std::setw(11) << "STAGE" << std::right
    << std::setw(10) << "pH" << std::setw(14) << "EC mS/cm" << std::setw(13) << "TDS ppm"
    << "\n";
  for (const auto& p : r.value("profiles", json::array())) {
    o << std::left << std::setw(11) << text(p["profile"]) << std::setw(11) << text(p["stage"])
      << std::right << std::setw(10) << (fixed(p["ph_min"], 1) + "-" + fixed(p["ph_max"], 1))
      << std::setw(14) << (fixed(p["ec_min_ms_cm"], 1) + "-" + fixed(p["ec_max_ms_cm"], 1))
      << std::setw(13) << (fixed(p["tds_min_ppm"], 0) + "-" + fixed(p["tds_max_ppm"], 0)) << "\n";
  }
  o << "(ppm at the " << r.value("tds_scale", 500) << " scale, sensors.tds.ec_scale)\n";
}

}  // namespace

// `profile list` and `profile show` with no hydrod: the table is built in, as
// it is in hydrod. Only the TDS scale is the config's, so the default's.
json offline_profiles(const std::optional<std::string>& crop, const Unreachable& why) {
  if (crop && crops::default_stage(*crop) == nullptr)
    throw UsageError("unknown crop '" + json_text::printable(*crop) + "' (see 'profile list')");
  const auto scale = conductivity::kDefaultScale;
  return {{"profiles", core::profile_rows(crop, scale)},
          {"tds_scale", conductivity::ppm_per_ms_cm(scale)},
          {"offline", std::string(why.what()) + "; EC at the default " +
                          std::to_string(conductivity::ppm_per_ms_cm(scale)) + " ppm per mS/cm"}};
}

int cmd_profile(const Args& args, Context& ctx) {
  bool as_json = false;
  std::optional<std::string> stage;
  std::string action, name;
  auto cli = command_parser(
      "profile list [--json]\n"
      "       hydroctl profile show NAME [--json]\n"
      "       hydroctl profile set NAME [--stage STAGE]\n"
      "       hydroctl profile clear",
      "Crop profiles: pH and EC bands of common NFT crops by growth stage\n"
      "(docs/profiles.md names the sources). The band in force follows the\n"
      "config's crop schedule and changes at local midnight; 'set' holds one\n"
      "profile until 'clear' hands the band back to the schedule. The FIS is\n"
      "unchanged: the band only decides when it may dose. 'list' and 'show'\n"
      "work without hydrod too, from the same built-in table.");
  cli.positional("ACTION", "list, show NAME, set NAME or clear", action).required();
  cli.positional("NAME", "a profile (see 'profile list')", name);
  cli.value("--stage", "STAGE", "with set: the growth stage", stage);
  cli.flag("--json", "the daemon's reply as is", as_json);
  if (!parse_args(cli, args, ctx)) return kOk;
  json req = {{"cmd", "profile"}, {"action", action}};
  if (action == "list" || action == "clear") {
    if (!name.empty()) throw UsageError("'profile " + action + "' takes no NAME");
  } else if (action == "show" || action == "set") {
    if (name.empty())
      throw UsageError("'profile " + action + "' needs a NAME (see 'profile list')");
    req["name"] = name;
  } else {
    throw UsageError("expected list, show, set or clear, not '" + action + "'");
  }
  if (stage) {
    if (action != "set") throw UsageError("--stage is only for 'profile set'");
    req["stage"] = *stage;
  }
  json r;
  try {
    r = call(ctx, req);
  } catch (const Unreachable& e) {
    if (action != "list" && action != "show") throw;
    r = offline_profiles(action == "show" ? std::optional<std::string>(name) : std::nullopt, e);
  }
  if (print_json(r, as_json, ctx)) return kOk;
  if (r.contains("profiles")) print_profiles(r, ctx.out);
  if (r.contains("offline")) {
    ctx.out << "active: unknown (" << text(r["offline"]) << ")\n";
    return kOk;
  }
  const json& act = r.value("active", json::object());
  ctx.out << "active: "
          << (act.value("profile", json()).is_string()
                  ? text(act["profile"]) + "/" + text(act["stage"]) + " (" + text(act["source"]) +
                        ")"
                  : std::string("none (the config's band)"))
          << "\n";
  if (r.contains("band")) {
    const json& b = r["band"];
    ctx.out << "band: pH " << fixed(b["ph_min"], 2) << "-" << fixed(b["ph_max"], 2) << ", EC "
            << fixed(b["ec_min_ms_cm"], 2) << "-" << fixed(b["ec_max_ms_cm"], 2) << " mS/cm (TDS "
            << fixed(b["tds_min_ppm"], 0) << "-" << fixed(b["tds_max_ppm"], 0) << " ppm)\n";
  }
  return kOk;
}

void print_grower(const json& s, std::ostream& o) {
  const json& band = s.value("band", json::object());
  o << "\nBand      pH " << fixed(band.value("ph_min", json()), 2) << "-"
    << fixed(band.value("ph_max", json()), 2) << ", EC "
    << fixed(band.value("ec_min_ms_cm", json()), 2) << "-"
    << fixed(band.value("ec_max_ms_cm", json()), 2) << " mS/cm (TDS "
    << fixed(band.value("tds_min_ppm", json()), 0) << "-"
    << fixed(band.value("tds_max_ppm", json()), 0) << " ppm at " << s.value("tds_scale", 500)
    << "), from " << text(band.value("source", json()), "?");
  const json& p = s.value("profile", json::object());
  if (p.value("profile", json()).is_string()) {
    o << ": " << text(p["profile"]) << "/" << text(p["stage"]) << " (" << text(p["source"]) << ")";
    if (p.value("days_since_planting", json()).is_number())
      o << ", day " << p["days_since_planting"].dump() << " since planting";
    if (p.value("next_change", json()).is_string()) o << ", next change " << text(p["next_change"]);
  }
  o << "\n";
  const json& h = s.value("probe_health", json::object());
  if (!h.is_object() || h.empty()) return;
  const json& ph = h.value("ph", json::object());
  o << "Probes    pH ";
  if (ph.value("slope_pct", json()).is_number())
    o << "slope " << fixed(ph["slope_pct"], 1) << " % of Nernst"
      << (ph.value("temperature_assumed", false) ? " (at 25 \u00b0C assumed: no temperature)" : "")
      << ", offset " << fixed(ph["offset_mv"], 1) << " mV, ";
  o << "calibrated "
    << (ph.value("calibrated_at", json()).is_string()
            ? show_time(ph["calibrated_at"]) + " (" + fixed(ph["age_days"], 0) + " days ago)"
            : std::string("never (the config's conversion)"));
  const json& tds = h.value("tds", json::object());
  o << "; TDS calibrated "
    << (tds.value("calibrated_at", json()).is_string()
            ? show_time(tds["calibrated_at"]) + " (" + fixed(tds["age_days"], 0) + " days ago)"
            : std::string("never"))
    << "\n";
}

}  // namespace hydro::cli
