#include "hydro/core/probe_health.hpp"

#include <algorithm>
#include <cmath>

#include "controller_rules.hpp"
#include "hydro/core/controller.hpp"
#include "text.hpp"

namespace hydro::core {

using detail::fixed;
using detail::kFarTail;

double nernst_mv_per_ph(double temperature_c) {
  constexpr double kR = 8.314462618, kF = 96485.33212;
  return 1000.0 * kR * (temperature_c + 273.15) * std::log(10.0) / kF;
}

ProbeHealthConfig read_probe_health(hydro::config::ObjectReader r) {
  ProbeHealthConfig c;
  c.worn_below_pct = r.number("worn_below_pct", c.worn_below_pct, 0, 100);
  c.calibration_due_days = r.number("calibration_due_days", c.calibration_due_days, 0, 3650);
  c.suspect_check = r.boolean("suspect_check", c.suspect_check);
  c.suspect_min_ph = r.number("suspect_min_ph", c.suspect_min_ph, 0.05, 7);
  r.finish();
  return c;
}

bool holds_ph_dosing(std::string_view code) { return code == kProbeSuspect; }

bool alarm_locks(const Alarm& a, Pump p) {
  return a.lockout == p || ((p == Pump::ph_up || p == Pump::ph_down) && holds_ph_dosing(a.code));
}

std::optional<std::string> implausible_ph_response(double before, double after, int sign, double far,
                                                   double margin_ph) {
  const double moved = (after - before) * sign;
  if (moved < -margin_ph)
    return "pH moved " + fixed(after - before, 2) + " against a pH " + (sign > 0 ? "Up" : "Down") + " dose";
  const double beyond = (after - far) * sign;
  if (beyond > margin_ph)
    return "pH moved " + fixed(after - before, 2) + ", " + fixed(beyond, 2) +
           " beyond the learned response's 99.9 % reach (" + fixed(far, 2) + ")";
  return std::nullopt;
}

// ---- the controller's side ----

Controller::CommandResult Controller::set_app_alarm(const Now& now, std::string_view code,
                                                     std::optional<std::string> message) {
  Actions out;
  if (message)
    raise(now, out, std::string(code), std::move(*message));
  else
    clear(out, std::string(code));
  if (!out.empty()) advance(now, out);
  return {true, {}, std::move(out)};
}

bool Controller::probe_response_plausible(const Now& now, Actions& out, const Effect& e,
                                          std::optional<double> ph) {
  const auto& cfg = cfg_.probe_health;
  if (!cfg.suspect_check || !ph) return true;
  for (Pump p : {Pump::ph_up, Pump::ph_down}) {
    if (!e.dosed[index(p)]) continue;
    const int sign = p == Pump::ph_up ? 1 : -1;
    // What this reservoir has shown so far (or the prior before any dose).
    const PumpResponse model(p, ps_.response, response_prior(now));
    // Its 99.9 % reach, not its 95 % one: a fresh model's first dose is
    // sized to cross the band with 2 % risk, so a real reservoir in the
    // prior's tail (soft water, a strong bottle) lands past the 95 % bound;
    // that is what adaptive dosing is for, not a probe fault.
    const double far = model.reach(e.ph_before, e.ms[index(p)], e.volume_l, 1.0 - kFarTail);
    if (auto why = implausible_ph_response(e.ph_before, *ph, sign, far, cfg.suspect_min_ph)) {
      raise(now, out, std::string(kProbeSuspect),
            std::string(to_string(p)) + " " + std::to_string(e.ms[index(p)]) + " ms at pH " +
                fixed(e.ph_before, 2) + ": " + *why +
                " (a drifting or fouled probe?); pH dosing stopped until acknowledged",
            true);
      return false;
    }
  }
  return true;
}

}  // namespace hydro::core
