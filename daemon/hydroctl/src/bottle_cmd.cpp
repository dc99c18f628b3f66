// hydroctl bottle: the dosing bottles hydrod tracks (docs/control.md, "Know
// the bottles"): listing them, stating a size, refilling.
#include <algorithm>
#include <iomanip>

#include "commands.hpp"

namespace hydro::cli {

using nlohmann::json;

void print_bottles(const json& s, std::ostream& o) {
  const json& bottles = s.contains("bottles") ? s["bottles"] : json();
  if (!bottles.is_object()) return;
  o << "\nBottles\n";
  for (const auto& p : pump_names(true)) {
    if (!bottles.contains(p)) continue;
    const json& b = bottles[p];
    o << "  " << std::left << std::setw(8) << p << std::right << ' ';
    if (b.value("size_ml", json()).is_number())
      o << fixed_text(b["remaining_ml"], 0) << " of " << fixed_text(b["size_ml"], 0) << " mL left, "
        << (b.value("days_left", json()).is_number() ? fixed_text(b["days_left"], 1) + " days"
                                                     : std::string("days unknown"));
    else
      o << "size not stated ('hydroctl bottle set " << p << " ML')";
    o << ", uses " << fixed_text(b.value("use_ml_per_day", json(0)), 1) << " mL/day\n";
  }
}

int cmd_bottle(const Args& args, Context& ctx) {
  std::string action, pump, ml;
  bool as_json = false;
  auto cli = command_parser(
      "bottle [list] [--json]\n"
      "       hydroctl bottle set PUMP ML\n"
      "       hydroctl bottle refill PUMP",
      "hydrod tracks what each dosing bottle holds from the doses it sends (at the\n"
      "pump's ml_per_s) and its use per day over the last 3 days. State a bottle's\n"
      "size when you fill it ('set': it is full now), and after each refill to that\n"
      "size say 'refill'. bottle_low_<pump> warns at dosing.bottle_low_pct of the\n"
      "size, with the days left; bottle_empty_<pump> is raised when the tracked mL\n"
      "reach 0, and also, with a lockout, when doses stop moving the reading (even\n"
      "with no size stated). 'set' or 'refill' clears both (docs/control.md).");
  cli.positional("ACTION", "list (default), set or refill", action);
  cli.positional("PUMP", pump_list(true), pump);
  cli.positional("ML", "the bottle's size in mL (set)", ml);
  cli.flag("--json", "the daemon's reply as is", as_json);
  if (!parse_args(cli, args, ctx)) return kOk;
  if (action.empty()) action = "list";
  json req = {{"cmd", "bottle"}, {"action", action}};
  if (action == "list") {
    if (!pump.empty()) throw UsageError("'bottle list' takes no PUMP");
  } else if (action == "set" || action == "refill") {
    if (const auto dosing = pump_names(true);
        std::find(dosing.begin(), dosing.end(), pump) == dosing.end())
      throw UsageError("'bottle " + action + "' needs a PUMP (" + pump_list(true) + ")" +
                       (pump.empty() ? "" : ", not '" + pump + "'"));
    req["pump"] = pump;
    if (action == "set") {
      if (ml.empty()) throw UsageError("'bottle set " + pump + "' needs the size in mL");
      req["ml"] = parse_number(ml, "ML");
    } else if (!ml.empty()) {
      throw UsageError("'bottle refill' takes no ML: it refills to the last size set");
    }
  } else {
    throw UsageError("expected list, set or refill, not '" + action + "'");
  }
  const json r = call(ctx, req);
  if (print_json(r, as_json, ctx)) return kOk;
  if (action == "list") {
    print_bottles(r, ctx.out);
  } else {
    const json& b = r["bottle"];
    ctx.out << pump << " bottle " << (action == "set" ? "set to " : "refilled to ")
            << fixed_text(b["size_ml"], 0) << " mL\n";
  }
  return kOk;
}

}  // namespace hydro::cli
