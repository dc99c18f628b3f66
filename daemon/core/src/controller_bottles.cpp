// Knowing the bottles (docs/control.md, "Know the bottles"): the mL each dose
// takes from its bottle, the pump's use per day, and the alarms bottle_low_
// and bottle_empty_<pump>, the latter also from doses that stop moving the
// reading when no size was ever stated.
#include <algorithm>
#include <cmath>

#include "hydro/core/controller.hpp"

#include "controller_rules.hpp"
#include "text.hpp"

namespace hydro::core {

using namespace detail;  // text.hpp, controller_rules.hpp

const char* to_string(BottleChange c) { return c == BottleChange::set ? "set" : "refill"; }

namespace {

std::int64_t hour_of(std::int64_t wall_ms) { return floor_div(wall_ms, kHourMs); }

std::string bottle_code(const char* what, Pump p) {
  return std::string("bottle_") + what + "_" + to_string(p);
}

std::string days_text(const BottleStatus& b) {
  if (!b.days_left) return "no use in the last " + std::to_string(kBottleUseWindowH / 24) + " days";
  return "about " + fixed(*b.days_left, 1) + " days at " + fixed(b.use_ml_per_day, 0) + " mL/day";
}

}  // namespace

void Controller::count_bottle(const Now& now, Pump pump, double ml) {
  if (!is_dosing_pump(pump)) return;
  auto& b = ps_.bottles[index(pump)];
  if (b.size_ml) b.remaining_ml = std::clamp(b.remaining_ml - ml, 0.0, *b.size_ml);
  const std::int64_t hour = hour_of(now.wall_ms);
  // Hours past the window go, and so do hours after this one: a wall clock
  // stepped back (NTP, `date`) would otherwise add a second bucket for an
  // hour, and the list could outgrow the window that restore checks it by.
  std::erase_if(b.use, [&](const UseBucket& u) {
    return u.hour <= hour - kBottleUseWindowH || u.hour > hour;
  });
  auto it = std::find_if(b.use.begin(), b.use.end(), [&](const UseBucket& u) { return u.hour == hour; });
  if (it == b.use.end()) it = b.use.insert(b.use.end(), {hour, 0});
  it->ml = std::max(0.0, it->ml + ml);
  if (!b.use_since_ms) b.use_since_ms = now.wall_ms;
  touch();
}

BottleStatus Controller::bottle_status(const Now& now, Pump pump) const {
  const auto& b = ps_.bottles[index(pump)];
  BottleStatus s;
  // The trailing window, or the time since the use was first tracked, but
  // at least an hour: one dose is not a day's use.
  if (b.use_since_ms) {
    const std::int64_t hour = hour_of(now.wall_ms);
    double ml = 0;
    for (const auto& u : b.use)
      if (u.hour > hour - kBottleUseWindowH) ml += u.ml;
    constexpr double kHour = static_cast<double>(kHourMs);
    const double window_ms = std::clamp(static_cast<double>(now.wall_ms - *b.use_since_ms), kHour,
                                        static_cast<double>(kBottleUseWindowH) * kHour);
    s.use_ml_per_day = ml / window_ms * 24 * kHour;
  }
  if (b.size_ml) {
    s.size_ml = b.size_ml;
    s.remaining_ml = b.remaining_ml;
    if (s.use_ml_per_day > 0) s.days_left = b.remaining_ml / s.use_ml_per_day;
    if (cfg_.dosing.bottle_low_pct > 0) s.low_ml = *b.size_ml * cfg_.dosing.bottle_low_pct / 100;
  }
  return s;
}

void Controller::judge_dry(const Now& now, Actions& out, Pump pump, double moved, double assured) {
  auto& b = ps_.bottles[index(pump)];
  const double min_step = pump == Pump::ab_mix ? kDryMinStepPpm : kDryMinStepPh;
  // Only a dose the model was sure would move the reading well beyond the
  // probe's noise can show a dry bottle; any other leaves the count alone.
  if (assured < min_step) return;
  const int before = b.dry_doses;
  b.dry_doses = moved < kDryFraction * assured ? b.dry_doses + 1 : 0;
  if (b.dry_doses != before) touch();
  if (b.dry_doses < kDryDoses) return;
  const std::string code = bottle_code("empty", pump);
  if (const Alarm* a = open_alarm(code); a != nullptr && a->latched) return;
  clear(out, code);  // the stated size's bottle_empty becomes the lockout
  const std::string name = to_string(pump);
  const bool ab = pump == Pump::ab_mix;
  raise(now, out, "bottle_empty_" + name,
        name + " bottle empty: " + std::to_string(b.dry_doses) + " doses in a row moved " +
            (ab ? "TDS " + fixed(moved, 0) + " ppm" : "pH " + fixed(moved, 2)) +
            " where the learned response expected at least " +
            (ab ? fixed(assured, 0) + " ppm" : fixed(assured, 2)) + "; " + name +
            " locked out until " +
            (b.size_ml ? "`hydroctl bottle refill " + name + "` (or set, or ack)"
                       : "`hydroctl bottle set " + name + " ML` (or ack)"),
        true, pump);
}

void Controller::update_bottle_alarms(const Now& now, Actions& out) {
  for (Pump p : {Pump::ph_up, Pump::ph_down, Pump::ab_mix}) {
    const BottleStatus b = bottle_status(now, p);
    const std::string name = to_string(p);
    if (!b.remaining_ml) {
      clear(out, bottle_code("low", p));
      clear(out, bottle_code("empty", p));
      continue;
    }
    if (b.low_ml && *b.remaining_ml <= *b.low_ml && *b.remaining_ml > 0)
      raise(now, out, "bottle_low_" + name,
            name + " bottle low: " + fixed(*b.remaining_ml, 0) + " mL of " + fixed(*b.size_ml, 0) +
                " mL left, " + days_text(b) + " (refill it, then `hydroctl bottle refill " + name +
                "`)");
    else
      clear(out, bottle_code("low", p));
    // Tracked to empty: not a lockout, as the pump's ml_per_s may be off;
    // doses that stop moving the reading lock it out (judge_dry).
    if (*b.remaining_ml <= 0)
      raise(now, out, "bottle_empty_" + name,
            name + " bottle empty: the doses sent have used up the " + fixed(*b.size_ml, 0) +
                " mL stated (refill it, then `hydroctl bottle refill " + name + "`)");
    else
      clear(out, bottle_code("empty", p));
  }
}

Controller::CommandResult Controller::set_bottle(const Now& now, Pump pump,
                                                 std::optional<double> size_ml) {
  const std::string name = to_string(pump);
  if (!is_dosing_pump(pump)) return {false, name + " has no bottle", {}};
  auto& b = ps_.bottles[index(pump)];
  if (size_ml && !(std::isfinite(*size_ml) && *size_ml > 0))
    return {false, "the bottle's size must be a positive number of mL", {}};
  if (!size_ml && !b.size_ml)
    return {false,
            name + " has no stated size to refill to: `hydroctl bottle set " + name + " ML` first",
            {}};
  const BottleChange change = size_ml ? BottleChange::set : BottleChange::refill;
  if (size_ml) b.size_ml = *size_ml;
  b.remaining_ml = *b.size_ml;
  b.dry_doses = 0;
  Actions out;
  // A full bottle mends an empty one: its lockout goes, and with it what the
  // dry doses taught (as an acknowledgement does).
  const std::string empty = bottle_code("empty", pump);
  if (const Alarm* a = open_alarm(empty)) {
    if (a->lockout) {
      ps_.no_effect[index(pump)] = 0;
      ps_.response.doses[index(pump)].clear();
    }
    out.push_back(AlarmCleared{a->id, a->code});
    std::erase_if(ps_.alarms, [&](const Alarm& x) { return x.code == empty; });
  }
  touch();
  const BottleStatus s = bottle_status(now, pump);
  out.push_back(BottleEvent{pump, change, *b.size_ml,
                            s.use_ml_per_day > 0 ? std::optional(s.use_ml_per_day) : std::nullopt,
                            s.days_left});
  advance(now, out);
  return {true, {}, std::move(out)};
}

}  // namespace hydro::core
