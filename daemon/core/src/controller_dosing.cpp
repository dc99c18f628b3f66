// The measuring and dosing steps: the FIS answer for a settled reading,
// shaped into doses within the caps (plan), sent, and judged after mixing.
#include "hydro/core/controller.hpp"
#include "hydro/core/probe_health.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "controller_rules.hpp"
#include "text.hpp"

namespace hydro::core {

using namespace detail;  // text.hpp, controller_rules.hpp

bool Controller::step_measuring(const Now& now, Actions& out) {
  const auto& c = cfg_.control;
  const MonoMs since = state_since_;
  std::optional<double> ph, tds, vol;
  bool waiting = false;
  if (ph_.healthy()) waiting |= !(ph = ph_.settled(since, c.settle_samples, c.settle_ph));
  if (tds_.healthy()) waiting |= !(tds = tds_.settled(since, c.settle_samples, c.settle_tds_ppm));
  if (cfg_.level.enabled && vol_.healthy())
    waiting |= !(vol = vol_.settled(since, c.settle_samples, c.settle_volume_l));
  if (waiting || still_moving(now, since)) return false;
  clear(out, "readings_unsettled");

  evaluate_effect(now, out, ph, tds);
  observe_drift(now, ph, tds);
  vol = plausible_volume(now, out, vol);

  std::vector<std::string> notes;
  if (vol && *vol < cfg_.level.low_l) {
    if (fill_needed()) {
      const auto& water = cfg_.dosing.pumps[index(Pump::water)];
      const double room_l = std::max(0.0, cfg_.level.reservoir.capacity_l - *vol);
      fill_ = Fill{*vol, 0, now.mono_ms,
                   static_cast<std::int64_t>(room_l * 1000.0 / water.ml_per_s * 1000.0)};
      enter(now, out, CycleState::filling,
            "volume " + fixed(*vol, 1) + " L below the low mark " + num(cfg_.level.low_l) + " L");
      return true;
    }
    notes.push_back("volume " + fixed(*vol, 1) + " L is low but the water pump is " +
                    (locked(Pump::water) ? "locked out" : "at its daily cap"));
  }
  if (!ph && !tds) {
    enter(now, out, CycleState::sensor_fault, "pH and TDS sensors faulty: nothing can be decided");
    return true;
  }

  // Decide. A faulty input is replaced by its band midpoint so the FIS still
  // answers for the other one; outputs of the faulty sensor are ignored.
  const Band& b = band();
  const double ph_in = ph.value_or((b.ph_min + b.ph_max) / 2);
  const double tds_in = tds.value_or((b.tds_min_ppm + b.tds_max_ppm) / 2);
  const FisOutput f = fis_(ph_in, tds_in);
  decision_ = Decision{ph_in, tds_in, vol ? *vol : vol_.value().value_or(cfg_.level.target_l)};
  auto ms_of = [](double v, bool fired) { return fired && std::isfinite(v) && v > 0 ? v : 0.0; };
  const std::string why = "fis: ph=" + fixed(ph_in, 2) + " tds=" + fixed(tds_in, 0) + " ppm";
  bool blocked = false;
  queue_.clear();
  if (ph) {
    plan_ph(now, f, *ph, why, notes, blocked);
  } else {
    notes.push_back("pH sensor faulty: no pH dose");
  }
  if (tds) {
    if (*tds < b.tds_min_ppm) {
      const double ab = ms_of(f.ab_mix_ms, f.ab_mix_fired);
      if (ab > 0) plan(now, Pump::ab_mix, ab, why, notes, blocked);
    }
  } else {
    notes.push_back("TDS sensor faulty: no AB mix dose");
  }
  std::string detail;
  for (const auto& n : notes) detail += (detail.empty() ? "" : "; ") + n;
  if (!queue_.empty()) {
    effect_ = Effect{ph.value_or(0), tds.value_or(0), decision_->volume_l, {}, {}, {}, {}, {}, now.wall_ms};
    enter(now, out, CycleState::dosing, detail.empty() ? why : why + "; " + detail);
    return true;
  }
  const MonoMs next = now.mono_ms + seconds_ms(c.recheck_s);
  if (blocked)
    enter(now, out, CycleState::lockout, detail, next);
  else
    enter(now, out, CycleState::idle, detail.empty() ? why + ": nothing to dose" : why + "; " + detail,
          next);
  return true;
}

void Controller::plan_ph(const Now& now, const FisOutput& f, double ph, const std::string& why,
                         std::vector<std::string>& notes, bool& blocked) {
  const Band& b = band();
  auto ms_of = [](double v, bool fired) { return fired && std::isfinite(v) && v > 0 ? v : 0.0; };
  // Adaptive dosing treats the band's outer edge_margin as not there yet
  // (a probe may read that far off): the last direction is forgotten only
  // well inside the band, and a reading in the margin gets a trim dose.
  const double edge = cfg_.control.adaptive ? ph_edge_margin(b) : 0.0;
  if (ph >= b.ph_min + edge && ph <= b.ph_max - edge && ps_.last_ph_direction != PhDirection::none) {
    ps_.last_ph_direction = PhDirection::none;
    touch();
  }
  // The band gates the FIS: pH Up only below it, pH Down only above it, so
  // both can never be planned in one cycle.
  double up = ph < b.ph_min ? ms_of(f.ph_up_ms, f.ph_up_fired) : 0.0;
  double down = ph > b.ph_max ? ms_of(f.ph_down_ms, f.ph_down_fired) : 0.0;
  std::string trim;
  // A trim is the model's dose alone (the FIS says 0 inside the band).
  if (edge > 0 && ph >= b.ph_min && ph < b.ph_min + edge) up = kTrimMs, trim = "pH Up";
  if (edge > 0 && ph <= b.ph_max && ph > b.ph_max - edge) down = kTrimMs, trim = "pH Down";
  if (!trim.empty())
    notes.push_back(trim + " trim: pH " + fixed(ph, 2) + " is within " + num(edge) +
                    " of the band's edge");
  const double margin = cfg_.dosing.reversal_margin_ph;
  // Adaptive: not for ever. After reversal_hold_s outside the band the
  // reversal is allowed, shaped so the model predicts it stays inside.
  const bool hold_over = reversal_hold_over(now);
  const std::string hold = hold_over ? " allowed: " + num(cfg_.control.reversal_hold_s / 60) +
                                           " min since the last pH dose, still outside the band"
                                     : "";
  if (up > 0 && ps_.last_ph_direction == PhDirection::down && ph > b.ph_min - margin) {
    notes.push_back(hold_over ? "pH Up" + hold
                              : "pH Up held back: the last pH dose was pH Down and pH " +
                                    fixed(ph, 2) + " is within " + num(margin) + " of the band");
    if (!hold_over) up = 0;
  }
  if (down > 0 && ps_.last_ph_direction == PhDirection::up && ph < b.ph_max + margin) {
    notes.push_back(hold_over ? "pH Down" + hold
                              : "pH Down held back: the last pH dose was pH Up and pH " +
                                    fixed(ph, 2) + " is within " + num(margin) + " of the band");
    if (!hold_over) down = 0;
  }
  if (up > 0) plan(now, Pump::ph_up, up, why, notes, blocked);
  if (down > 0) plan(now, Pump::ph_down, down, why, notes, blocked);
  if (up == 0 && down == 0 && trim.empty()) plan_ahead(now, ph, why, notes, blocked);
}

void Controller::plan(const Now& now, Pump pump, double fis_ms, const std::string& why,
                      std::vector<std::string>& notes, bool& blocked, std::optional<Aim> aim) {
  const auto& pc = cfg_.dosing.pumps[index(pump)];
  const std::string name = to_string(pump);
  if (locked(pump)) {
    notes.push_back(name + " locked out: acknowledge its alarm to release it");
    blocked = true;
    return;
  }
  const auto model = response_model(now, pump);
  const auto shaped = model ? std::optional(shape_dose(*model, pump, aim)) : std::nullopt;
  auto ms = static_cast<std::int64_t>(std::llround(std::min(shaped ? shaped->pulse_ms : fis_ms, 1e9)));
  std::string reason = why + " -> " + name + " " + std::to_string(ms) + " ms";
  // The FIS may ask for more than a pump may give at once; the firmware would
  // reject a pulse over its compiled maximum, so clamp (never exceed the cap).
  if (ms > pc.max_dose_ms) {
    ms = pc.max_dose_ms;
    reason += ", clamped to the per-dose cap " + std::to_string(ms) + " ms";
  }
  const std::int64_t left = day_remaining_ms(pump);
  if (ms > left) {
    ms = left;
    reason += ", limited by the daily cap (" + std::to_string(left) + " ms left)";
  }
  // Out of band with even the minimum pulse held back by the far edge: that
  // would leave the reservoir out of band for good. The minimum pulse goes
  // if the model gives it a small chance of passing the far edge. So does a
  // dose held near the centre (an Aim): its far side is still in the band,
  // and a fresh model would otherwise let pH wander to the edge first.
  if (ms < pc.min_pulse_ms && shaped && shaped->far_edge_limited && left >= pc.min_pulse_ms &&
      (fis_ms > kTrimMs || aim)) {
    const double from = pump == Pump::ab_mix ? decision_->tds_ppm : decision_->ph;
    const double risk = model->crossing_risk(from, pc.min_pulse_ms, shaped->far, decision_->volume_l);
    if (risk <= kMinPulseRisk) {
      ms = pc.min_pulse_ms;
      reason += ", raised to the minimum pulse (" + fixed(100 * risk, 0) +
                " % chance of passing the far edge)";
    }
  }
  if (ms < pc.min_pulse_ms) {
    notes.push_back(left < pc.min_pulse_ms ? name + " at its daily cap"
                    : shaped && shaped->far_edge_limited
                        ? name + " " + std::to_string(ms) +
                              " ms skipped: the model predicts the minimum pulse " +
                              std::to_string(pc.min_pulse_ms) + " ms could cross the band"
                        : name + " " + std::to_string(ms) + " ms skipped: below the minimum pulse " +
                              std::to_string(pc.min_pulse_ms) + " ms");
    return;
  }
  double expected_move = 0, assured_move = 0;
  if (shaped) {
    reason += " (" + record_shaping(now, *model, pump, fis_ms, static_cast<int>(ms), *shaped) + ")";
    const auto& s = *last_shaping_;
    expected_move = std::fabs(s.predicted - s.from);
    // The near end of the central 95 %, in the pump's direction.
    assured_move = pump == Pump::ph_down ? s.from - s.high : s.low - s.from;
  }
  queue_.push_back({pump, static_cast<int>(ms), reason, expected_move, assured_move, aim.has_value()});
}

bool Controller::step_dosing(const Now& now, Actions& out) {
  while (!queue_.empty()) {
    const Planned p = queue_.front();
    queue_.erase(queue_.begin());
    const auto& pc = cfg_.dosing.pumps[index(p.pump)];
    // Re-checked per pulse: a sensor may fail, a lockout fire or a manual
    // dose use up the day between two pulses of one cycle.
    const int ms = static_cast<int>(std::min<std::int64_t>(
        {p.pulse_ms, pc.max_dose_ms, day_remaining_ms(p.pump)}));
    const char* skip = locked(p.pump)                ? "locked out"
                       : !decision_sensor_ok(p.pump) ? "its sensor is faulty"
                       : ms < pc.min_pulse_ms        ? "daily cap reached"
                                                     : nullptr;
    if (skip != nullptr) {
      out.push_back(CycleEvent{state_, state_,
                               std::string(to_string(p.pump)) + " skipped: " + skip});
      continue;
    }
    send_pulse(now, out, p.pump, ms, p.reason, false);
    if (effect_) {
      effect_->dosed[index(p.pump)] = true;
      effect_->ms[index(p.pump)] = ms;
      effect_->expected_move[index(p.pump)] = p.expected_move;
      effect_->assured_move[index(p.pump)] = p.assured_move;
      effect_->aimed[index(p.pump)] = p.aimed;
    }
    return false;  // one pulse at a time: the next waits for DONE
  }
  const bool dosed = effect_ && std::any_of(effect_->dosed.begin(), effect_->dosed.end(),
                                            [](bool d) { return d; });
  if (dosed)
    enter(now, out, CycleState::mixing, "mixing after the dose",
          now.mono_ms + seconds_ms(cfg_.control.mix_s));
  else
    enter(now, out, CycleState::idle, "no dose given",
          now.mono_ms + seconds_ms(cfg_.control.recheck_s));
  return true;
}

void Controller::evaluate_effect(const Now& now, Actions& out, std::optional<double> ph,
                                 std::optional<double> tds) {
  if (!effect_) return;
  const Effect e = *effect_;
  effect_.reset();
  // Adaptive: what the reservoir drifted by itself during the mixing wait
  // (a crop's acid, a minute's worth) is not the dose's doing. The dose is
  // judged and learned on the rest, once the drift is told from the noise
  // and from a step: a correction the readings do not bear out could hide
  // a dry bottle.
  auto drifted = [&](const DriftEstimator& d) {
    return d.consistent() ? d.change(e.wall_ms, now.wall_ms - e.wall_ms) : 0.0;
  };
  if (cfg_.control.adaptive) {
    if (ph) ph = *ph - drifted(ph_drift_);
    if (tds) tds = *tds - drifted(tds_drift_);
  }
  const auto& d = cfg_.dosing;
  const bool probe_ok = probe_response_plausible(now, out, e, ph);
  auto judge = [&](Pump p, bool worked, const std::string& expected) {
    // A small dose held near the centre, of a model not yet sure it moves
    // pH beyond the noise (a strong buffer not yet learned), tells nothing
    // of the pump: it is learned from, not judged.
    if (!worked && e.aimed[index(p)] && e.assured_move[index(p)] < kAimedJudgedMinPh) return;
    int& n = ps_.no_effect[index(p)];
    touch();
    if (worked) {
      n = 0;
      return;
    }
    ++n;
    const std::string name = to_string(p);
    out.push_back(CycleEvent{state_, state_,
                             name + " dose without effect (" + std::to_string(n) + " of " +
                                 std::to_string(d.no_effect_doses) + ")"});
    if (n >= d.no_effect_doses)
      raise(now, out, "no_effect_" + name,
            std::to_string(n) + " doses of " + name + " in a row without " + expected +
                " (empty bottle or clogged pump?); " + name + " locked out until acknowledged",
            true, p);
  };
  // An adaptive dose may be meant to move less than the configured minimum
  // (a trim, a weak buffer): it is judged on half its predicted move then.
  auto expected = [&](Pump p, double configured) {
    const double m = e.expected_move[index(p)];
    return m > 0 ? std::min(configured, 0.5 * m) : configured;
  };
  const double up_min = expected(Pump::ph_up, d.no_effect_ph);
  const double down_min = expected(Pump::ph_down, d.no_effect_ph);
  const double ab_min = expected(Pump::ab_mix, d.no_effect_tds_ppm);
  if (e.dosed[index(Pump::ph_up)] && ph && probe_ok)
    judge(Pump::ph_up, *ph - e.ph_before >= up_min, "pH rising by at least " + num(up_min));
  if (e.dosed[index(Pump::ph_down)] && ph && probe_ok)
    judge(Pump::ph_down, e.ph_before - *ph >= down_min, "pH falling by at least " + num(down_min));
  if (e.dosed[index(Pump::ab_mix)] && tds)
    judge(Pump::ab_mix, *tds - e.tds_before >= ab_min,
          "TDS rising by at least " + num(ab_min) + " ppm");
  // A dry bottle shows sooner than no_effect's count, where the model is sure.
  if (ph && probe_ok)
    for (Pump p : {Pump::ph_up, Pump::ph_down})
      if (e.dosed[index(p)])
        judge_dry(now, out, p, (p == Pump::ph_up ? 1 : -1) * (*ph - e.ph_before),
                  e.assured_move[index(p)]);
  if (e.dosed[index(Pump::ab_mix)] && tds)
    judge_dry(now, out, Pump::ab_mix, *tds - e.tds_before, e.assured_move[index(Pump::ab_mix)]);
  // Every dose that moved the reading beyond its noise is an experiment:
  // what it did is learned (a weak buffer's small moves too, or the model
  // would keep dosing too little until the pump is locked out).
  for (Pump p : {Pump::ph_up, Pump::ph_down})
    if (e.dosed[index(p)] && ph && probe_ok && std::fabs(*ph - e.ph_before) >= kLearnMinPh)
      learn(now, p, e.ph_before, *ph, e);
  if (e.dosed[index(Pump::ab_mix)] && tds && *tds - e.tds_before >= kLearnMinPpm)
    learn(now, Pump::ab_mix, e.tds_before, *tds, e);
}

void Controller::send_pulse(const Now& now, Actions& out, Pump pump, int pulse_ms,
                            std::string reason, bool manual) {
  const double ml = pulse_ms * cfg_.dosing.pumps[index(pump)].ml_per_s / 1000.0;
  const std::int64_t id = ++ps_.last_dose_id;
  // Counted when sent, not when done: a crash mid-pulse can never free budget.
  ps_.today[index(pump)].ms += pulse_ms;
  ps_.today[index(pump)].ml += ml;
  if (pump == Pump::water) ps_.fills.push_back({now.wall_ms, pulse_ms});
  if (pump == Pump::ph_up) ps_.last_ph_direction = PhDirection::up;
  if (pump == Pump::ph_down) ps_.last_ph_direction = PhDirection::down;
  if (pump == Pump::ph_up || pump == Pump::ph_down) {
    ps_.last_ph_dose_ms = now.wall_ms;
    last_ph_pump_ = pump;
  }
  if (pump == Pump::water) ps_.water_l += ml / 1000.0;
  // Any pulse moves the level the drift fits see: a new stretch.
  ph_drift_.break_stretch();
  tds_drift_.break_stretch();
  touch();
  count_bottle(now, pump, ml);
  inflight_ = Inflight{id, pump, pulse_ms, now.mono_ms, std::nullopt, manual, ml};
  expect_dose_step(now, pump, pulse_ms);
  SendPulse pulse{id, pump, pulse_ms, ml, std::move(reason), std::nullopt, std::nullopt};
  if (is_dosing_pump(pump)) {
    const BottleStatus b = bottle_status(now, pump);
    pulse.bottle_remaining_ml = b.remaining_ml;
    pulse.bottle_days_left = b.days_left;
  }
  out.push_back(std::move(pulse));
}

}  // namespace hydro::core
