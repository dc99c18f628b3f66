// The step a dose the controller starts makes in the readings (docs/control.md,
// "Filter and plausibility"): the channels it moves are told to expect it, so
// the dose arriving at the probe is not taken for a probe fault (a sensor
// alarm the controller caused itself, and a cycle waiting on it).
#include <cmath>

#include "controller_rules.hpp"
#include "hydro/core/controller.hpp"
#include "text.hpp"

namespace hydro::core {

using detail::kFarTail;
using detail::seconds_ms;

namespace {

// Drinking water lies within pH 6.5-8.5 (WHO guideline, US EPA secondary
// standard). A mix of two solutions reads between their pHs (the charge
// balance of the mix is the weighted sum of theirs), so water moves the
// tank's pH towards this range, and no further than it.
constexpr double kSupplyPhMin = 6.5;
constexpr double kSupplyPhMax = 8.5;

}  // namespace

void Controller::expect_dose_step(const Now& now, Pump pump, int pulse_ms) {
  const auto& c = cfg_.control;
  const double mix_s = pump == Pump::water ? cfg_.level.mix_after_fill_s : c.mix_s;
  // Settled: the pulse (and DONE's grace), the mixing wait, and the two more
  // mixing times still_moving may wait for a slow mix.
  const MonoMs until = now.mono_ms + pulse_ms + cfg_.dosing.done_grace_ms + seconds_ms(mix_s) +
                       2 * seconds_ms(c.mix_s);
  const double volume_l =
      vol_.value().value_or(decision_ ? decision_->volume_l : cfg_.level.target_l);
  if (pump == Pump::water) {
    // Dilution: at most to tds * V / (V + added), for supply water of 0 ppm.
    const double added_l = pulse_ms * cfg_.dosing.pumps[index(Pump::water)].ml_per_s / 1e6;
    if (const auto tds = tds_.value())
      tds_.expect_step(now.mono_ms,
                       {StepDirection::down, *tds * added_l / (volume_l + added_l), until});
    if (const auto ph = ph_.value()) {
      ph_.expect_step(now.mono_ms, {StepDirection::up, kSupplyPhMax - *ph, until});
      ph_.expect_step(now.mono_ms, {StepDirection::down, *ph - kSupplyPhMin, until});
    }
    return;
  }
  SensorChannel& channel = pump == Pump::ab_mix ? tds_ : ph_;
  const auto from = channel.value();
  if (!from) return;  // faulty or empty: it relearns its median anyway
  // What this reservoir has shown so far (the prior before any dose), at its
  // far tail: about the furthest this dose can move the reading.
  const PumpResponse model(pump, ps_.response, response_prior(now));
  const double reach = model.reach(*from, pulse_ms, volume_l, 1.0 - kFarTail);
  channel.expect_step(now.mono_ms, {pump == Pump::ph_down ? StepDirection::down : StepDirection::up,
                                    std::fabs(reach - *from), until});
}

}  // namespace hydro::core
