// Adaptive dosing: what the controller learns from every dose and how it
// shapes the FIS's answer with it (docs/control.md, "Adaptive dosing"). The
// model itself is response.cpp; this is the controller's side of it.
#include <algorithm>
#include <cmath>

#include "hydro/core/controller.hpp"
#include "controller_rules.hpp"
#include "text.hpp"

namespace hydro::core {

using namespace detail;  // text.hpp, controller_rules.hpp

double ph_edge_margin(const Band& b) { return std::min(0.1, 0.1 * (b.ph_max - b.ph_min)); }
// The margin plus the probe's own noise.
double ph_far_guard(const Band& b) { return ph_edge_margin(b) + std::min(0.05, 0.05 * (b.ph_max - b.ph_min)); }
double tds_far_guard(const Band& b) { return std::min(10.0, 0.1 * (b.tds_max_ppm - b.tds_min_ppm)); }

ResponsePrior Controller::response_prior(const Now& now) const {
  ResponsePrior p;
  for (Pump pump : {Pump::ph_up, Pump::ph_down, Pump::ab_mix}) {
    p.ml_per_s[index(pump)] = cfg_.dosing.pumps[index(pump)].ml_per_s;
    p.bottle[index(pump)] = cfg_.dosing.bottles[index(pump)];
  }
  p.spread = cfg_.control.prior_spread;
  p.forgetting = {now.wall_ms, cfg_.control.response_memory_days, ps_.water_l, cfg_.level.target_l};
  return p;
}

void Controller::learn(const Now& now, Pump pump, double before, double after, const Effect& e) {
  // `after` is corrected for the drift during the mixing wait (evaluate_effect).
  DoseObservation o{before, after, e.ms[index(pump)], e.volume_l, now.wall_ms, false, ps_.water_l};
  // A dose the model cannot use (an implausible move) teaches nothing.
  if (validate_observation(pump, o)) return;
  auto& doses = ps_.response.doses[index(pump)];
  doses.push_back(o);
  if (doses.size() > kMaxObservations)
    doses.erase(doses.begin(), doses.end() - static_cast<std::ptrdiff_t>(kMaxObservations));
  touch();
}

std::optional<PumpResponse> Controller::response_model(const Now& now, Pump pump) const {
  if (!cfg_.control.adaptive || !decision_ || !is_dosing_pump(pump)) return std::nullopt;
  return PumpResponse(pump, ps_.response, response_prior(now));
}

ShapedDose Controller::shape_dose(const PumpResponse& model, Pump pump, std::optional<Aim> aim) const {
  const Band& b = band();
  const double v = decision_->volume_l;
  const double risk = cfg_.control.far_edge_risk;
  if (pump == Pump::ab_mix)
    return model.shape(decision_->tds_ppm, aim ? aim->target : (b.tds_min_ppm + b.tds_max_ppm) / 2,
                       aim ? aim->far : b.tds_max_ppm - tds_far_guard(b), v, risk);
  if (aim) return model.shape(decision_->ph, aim->target, aim->far, v, risk);
  const double far = pump == Pump::ph_up ? b.ph_max - ph_far_guard(b) : b.ph_min + ph_far_guard(b);
  return model.shape(decision_->ph, (b.ph_min + b.ph_max) / 2, far, v, risk);
}

std::string Controller::record_shaping(const Now& now, const PumpResponse& model, Pump pump,
                                       double fis_ms, int sent_ms, const ShapedDose& shaped) {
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
  s.target = shaped.target;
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

void Controller::observe_drift(const Now& now, std::optional<double> ph, std::optional<double> tds) {
  // A settled reading far off the stretch's fit is a spike (a bubble, a
  // loose cable) and neither fits nor doses ahead; three in a row are a
  // step no pulse explains (a grower's top-up), a new stretch.
  auto screen = [&](DriftEstimator& d, int& outliers, double v, double floor) {
    const auto e = d.expected(now.wall_ms);
    const bool off = e && std::fabs(v - *e) > std::max(floor, kOutlierSigmas * d.scatter());
    if (off && ++outliers < kOutliersForStep) return false;
    if (off) d.break_stretch();
    outliers = 0;
    d.add(now.wall_ms, v);
    return true;
  };
  ph_outlier_now_ = ph && !screen(ph_drift_, ph_outliers_, *ph, kOutlierMinPh);
  if (tds) screen(tds_drift_, tds_outliers_, *tds, kOutlierMinPpm);
}

void Controller::plan_ahead(const Now& now, double ph, const std::string& why,
                            std::vector<std::string>& notes, bool& blocked) {
  const auto& c = cfg_.control;
  if (!c.adaptive || !c.predictive) return;
  const Band& b = band();
  // The margins are the trims' (and beyond them the FIS's).
  if (ph < b.ph_min + ph_edge_margin(b) || ph > b.ph_max - ph_edge_margin(b)) return;
  if (ph_outlier_now_) {
    notes.push_back("pH " + fixed(ph, 2) + " is off the drift's line: no dose ahead of it");
    return;
  }
  // A new tank is the band's business (the FIS and the trims): pH is held
  // about the centre once the readings have been watched long enough to
  // tell a drift from the daily wave (about a day: kDriftKnownShare).
  const DriftRate d = ph_drift_.mean();
  const double m = c.drift_memory_days;
  if (d.data_days < std::min(kDriftKnownDays, kDriftKnownShare * m * (1.0 - std::exp(-1.0 / m)))) return;
  const bool known = std::fabs(d.per_day) >= kDriftMinPhPerDay && std::fabs(d.per_day) >= DriftEstimator::kSigmas * d.sd_per_day;
  // The saw-tooth about the centre: dosed back past it by `swing`, the
  // drift carries pH through it to `swing` on the other side, which takes
  // 1 / predict_doses_per_day at this drift.
  const double centre = (b.ph_min + b.ph_max) / 2;
  const double room = (b.ph_max - b.ph_min) / 2 - ph_far_guard(b);
  const double swing = known ? std::clamp(std::fabs(d.per_day) / (2 * c.predict_doses_per_day),
                                          std::min(kMinSwingPh, room / 2), room / 2)
                             : std::min(kMinSwingPh, room / 2);
  // Where the next decision would find it.
  const double ahead = ph + (known ? ph_drift_.change(now.wall_ms, seconds_ms(c.recheck_s + c.mix_s)) : 0.0);
  const double off = ahead - centre;
  // Ahead of a known drift, past the swing on the side it drifts to; a
  // known drift back towards the centre brings pH back by itself. Without
  // one (the steps of AB mix or top-ups, a drift too slow to know) further
  // out, on either side: held near the centre, not only inside the band.
  const bool with_drift = known && off * d.per_day > 0;
  if (known && !with_drift) return;
  const double hold = std::max(swing, kCentreHoldShare * room);
  if (std::fabs(off) < (with_drift ? swing : hold)) return;
  const double sign = off > 0 ? 1.0 : -1.0;
  const Pump pump = sign > 0 ? Pump::ph_down : Pump::ph_up;
  // A reversal of the last pH dose wastes both bottles: pH held off the
  // centre after an overshoot waits for the drift to bring it back. Only a
  // known drift that would carry it past the edge margin within
  // kReversalLookaheadH reverses (a drift that turned: new water, another
  // feed), ahead of the edge rather than at it.
  if (last_ph_pump_ && *last_ph_pump_ != pump) {
    if (!with_drift) return;
    const double soon = ph + ph_drift_.change(now.wall_ms, kReversalLookaheadH * kHourMs);
    if (soon > b.ph_min + ph_edge_margin(b) && soon < b.ph_max - ph_edge_margin(b)) return;
  }
  const double target = with_drift ? centre - sign * swing : centre;
  const std::string name = pump == Pump::ph_down ? "pH Down" : "pH Up";
  notes.push_back(with_drift ? name + " ahead of the drift: " + (d.per_day > 0 ? "+" : "") + fixed(d.per_day, 2) +
                                   " pH/day (+-" + fixed(d.sd_per_day, 2) + "), pH " + fixed(ph, 2) +
                                   " would reach " + fixed(ahead, 2) + ", aiming at " + fixed(target, 2)
                             : name + " towards the centre: pH " + fixed(ph, 2) + " is " + fixed(std::fabs(off), 2) +
                                   " from " + fixed(centre, 2));
  // Never so far that the other side's hold would dose back (a reversal).
  plan(now, pump, kTrimMs, why, notes, blocked, Aim{target, centre - sign * hold});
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
  // The readings start again from the new water: its jump is no spike (no
  // sensor alarm), and its drift is its own.
  if (refill) {
    forget_tank(ps_.response);
    ph_.relearn();
    tds_.relearn();
    ph_drift_.reset();
    tds_drift_.reset();
  }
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

void Controller::fill_response_status(const Now& now, Status& s) const {
  s.adaptive = cfg_.control.adaptive;
  s.last_shaping = last_shaping_;
  const Band& b = band();
  const double v = cfg_.level.enabled ? vol_.value().value_or(cfg_.level.target_l)
                                      : cfg_.level.target_l;
  const double ph = ph_.value().value_or((b.ph_min + b.ph_max) / 2);
  const double tds = tds_.value().value_or((b.tds_min_ppm + b.tds_max_ppm) / 2);
  for (Pump p : {Pump::ph_up, Pump::ph_down, Pump::ab_mix})
    s.response[index(p)] = PumpResponse(p, ps_.response, response_prior(now))
                               .summary(p == Pump::ab_mix ? tds : ph, v);
}

}  // namespace hydro::core
