// Adaptive dosing: what the controller learns from every dose and how it
// shapes the FIS's answer with it (docs/control.md, "Adaptive dosing"). The
// model itself is response.cpp; this is the controller's side of it.
#include <algorithm>
#include <cmath>

#include "hydro/core/controller.hpp"
#include "text.hpp"

namespace hydro::core {

using detail::fixed;
using detail::seconds_ms;

double ph_edge_margin(const Band& b) { return std::min(0.1, 0.1 * (b.ph_max - b.ph_min)); }
// The margin plus the probe's own noise.
double ph_far_guard(const Band& b) { return ph_edge_margin(b) + std::min(0.05, 0.05 * (b.ph_max - b.ph_min)); }
double tds_far_guard(const Band& b) { return std::min(10.0, 0.1 * (b.tds_max_ppm - b.tds_min_ppm)); }

ResponsePrior Controller::response_prior() const {
  ResponsePrior p;
  for (Pump pump : {Pump::ph_up, Pump::ph_down, Pump::ab_mix}) {
    p.ml_per_s[index(pump)] = cfg_.dosing.pumps[index(pump)].ml_per_s;
    p.bottle[index(pump)] = cfg_.dosing.bottles[index(pump)];
  }
  p.spread = cfg_.control.prior_spread;
  return p;
}

void Controller::learn(const Now& now, Pump pump, double before, double after, const Effect& e) {
  DoseObservation o{before, after, e.ms[index(pump)], e.volume_l, now.wall_ms};
  // A dose the model cannot use (an implausible move) teaches nothing.
  if (validate_observation(pump, o)) return;
  auto& doses = ps_.response.doses[index(pump)];
  doses.push_back(o);
  if (doses.size() > kMaxObservations)
    doses.erase(doses.begin(), doses.end() - static_cast<std::ptrdiff_t>(kMaxObservations));
  touch();
}

std::optional<PumpResponse> Controller::response_model(Pump pump) const {
  if (!cfg_.control.adaptive || !decision_ || !is_dosing_pump(pump)) return std::nullopt;
  return PumpResponse(pump, ps_.response, response_prior());
}

ShapedDose Controller::shape_dose(const PumpResponse& model, Pump pump) const {
  const Band& b = band();
  const double v = decision_->volume_l;
  if (pump == Pump::ab_mix)
    return model.shape(decision_->tds_ppm, (b.tds_min_ppm + b.tds_max_ppm) / 2,
                       b.tds_max_ppm - tds_far_guard(b), v, cfg_.control.far_edge_risk);
  const double far = pump == Pump::ph_up ? b.ph_max - ph_far_guard(b) : b.ph_min + ph_far_guard(b);
  return model.shape(decision_->ph, (b.ph_min + b.ph_max) / 2, far, v, cfg_.control.far_edge_risk);
}

std::string Controller::record_shaping(const Now& now, const PumpResponse& model, Pump pump,
                                       double fis_ms, int sent_ms, const ShapedDose& shaped) {
  const Band& b = band();
  const bool ab = pump == Pump::ab_mix;
  const double from = ab ? decision_->tds_ppm : decision_->ph;
  const ShapedDose p = model.predict(from, sent_ms, decision_->volume_l);
  DoseShaping s;
  s.pump = pump;
  s.fis_ms = fis_ms;
  s.sent_ms = sent_ms;
  s.from = from;
  s.predicted = p.predicted;
  s.low = p.low;
  s.high = p.high;
  s.target = ab ? (b.tds_min_ppm + b.tds_max_ppm) / 2 : (b.ph_min + b.ph_max) / 2;
  s.far_edge_limited = shaped.far_edge_limited;
  s.learned_doses = model.doses();
  s.wall_ms = now.wall_ms;
  last_shaping_ = s;
  const int digits = ab ? 0 : 2;
  const std::string unit = ab ? " ppm" : "";
  const std::string what = ab ? "TDS " : "pH ";
  return "FIS said " + std::to_string(std::llround(fis_ms)) + " ms; model (" +
         std::to_string(s.learned_doses) + " doses learned) predicts " + what +
         fixed(p.predicted, digits) + unit + " (" + fixed(p.low, digits) + "-" +
         fixed(p.high, digits) + ") for " + std::to_string(sent_ms) + " ms, aiming at " +
         fixed(s.target, digits) + unit +
         (shaped.far_edge_limited ? ", held back from the far edge" : "") + "; sent " +
         std::to_string(sent_ms) + " ms";
}

bool Controller::reversal_hold_over(const Now& now) const {
  return cfg_.control.adaptive && ps_.last_ph_dose_ms &&
         now.wall_ms - *ps_.last_ph_dose_ms >= seconds_ms(cfg_.control.reversal_hold_s);
}

bool Controller::still_moving(const Now& now, MonoMs since) const {
  // A slow mix (a large tank, a weak stirrer) is still moving at the end of
  // the mixing wait; learning from it, and deciding from it, would under-read
  // the dose and overdose the next one. Wait until the median of the newest
  // 2 x settle_samples readings is within settle/8 of the one before them,
  // at most two more mixing times.
  const auto& c = cfg_.control;
  if (!c.adaptive || !effect_ || now.mono_ms - since >= 2 * seconds_ms(c.mix_s)) return false;
  const int n = std::min(2 * c.settle_samples, 15);
  auto moving = [&](const SensorChannel& ch, double limit) {
    if (!ch.healthy()) return false;
    const auto d = ch.drift(since, n);
    return !d || std::fabs(*d) > limit;
  };
  const bool ph_dosed = effect_->dosed[index(Pump::ph_up)] || effect_->dosed[index(Pump::ph_down)];
  return (ph_dosed && moving(ph_, c.settle_ph / 8)) ||
         (effect_->dosed[index(Pump::ab_mix)] && moving(tds_, c.settle_tds_ppm / 8));
}

Controller::CommandResult Controller::reset_response(const Now& now, std::optional<Pump> pump,
                                                     const std::string& why, bool refill) {
  if (pump && !is_dosing_pump(*pump))
    return {false, std::string(to_string(*pump)) + " has no learned response", {}};
  if (refill && pump) return {false, "a refill resets every pump, not one", {}};
  // A refill changes the water, not the bottles (docs/control.md, "Reset").
  if (refill) forget_tank(ps_.response);
  for (Pump p : {Pump::ph_up, Pump::ph_down, Pump::ab_mix})
    if (!refill && (!pump || *pump == p)) ps_.response.doses[index(p)].clear();
  touch();
  Actions out;
  out.push_back(CycleEvent{state_, state_,
                           refill ? "learned response reset: " + why +
                                        " (bottle strengths kept, the buffer is learned again)"
                                  : std::string("learned response of ") +
                                        (pump ? to_string(*pump) : "every pump") + " reset: " + why});
  advance(now, out);
  return {true, {}, std::move(out)};
}

void Controller::fill_response_status(Status& s) const {
  s.adaptive = cfg_.control.adaptive;
  s.last_shaping = last_shaping_;
  const Band& b = band();
  const double v = cfg_.level.enabled ? vol_.value().value_or(cfg_.level.target_l)
                                      : cfg_.level.target_l;
  const double ph = ph_.value().value_or((b.ph_min + b.ph_max) / 2);
  const double tds = tds_.value().value_or((b.tds_min_ppm + b.tds_max_ppm) / 2);
  for (Pump p : {Pump::ph_up, Pump::ph_down, Pump::ab_mix})
    s.response[index(p)] = PumpResponse(p, ps_.response, response_prior())
                               .summary(p == Pump::ab_mix ? tds : ph, v);
}

}  // namespace hydro::core
