// Level control: when a fill is needed, running it, and ending it.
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

bool Controller::fill_needed() const {
  const auto v = vol_.value();
  const auto& water = cfg_.dosing.pumps[index(Pump::water)];
  // An implausible drop waits for the sonar or the grower's acknowledgement,
  // not for another measurement every few seconds.
  const Alarm* implausible = open_alarm("level_implausible");
  return cfg_.level.enabled && v && *v < cfg_.level.low_l && !(implausible && !implausible->acked) &&
         !locked(Pump::water) && day_remaining_ms(Pump::water) >= water.min_pulse_ms;
}

std::optional<std::string> Controller::volume_untrusted(bool need_reading) const {
  if (!cfg_.level.enabled) return "level control is off (level.enabled false)";
  if (!vol_.healthy()) return "the level sensor is faulty: " + vol_.fault_detail();
  if (need_reading && !vol_.value()) return "no level reading yet";
  if (const Alarm* a = open_alarm("level_implausible"); a && !a->acked)
    return "the level reading is implausible (alarm " + std::to_string(a->id) +
           " level_implausible; acknowledge it if the drop is real)";
  return std::nullopt;
}

std::optional<std::string> Controller::manual_water_check(const Now& now, int pulse_ms) const {
  if (auto why = volume_untrusted(true))
    return "water refused: the room in the tank is unknown (" + *why + ")";
  const auto& l = cfg_.level;
  const auto& c = cfg_.control;
  const auto& wp = cfg_.dosing.pumps[index(Pump::water)];
  // Settled, as each chunk of a fill is followed by settled readings: the
  // filtered level lags a rising tank, and a dose sized on it would overfill.
  const auto v = vol_.settled(0, c.settle_samples, c.settle_volume_l);
  if (!v)
    return "water refused: the level has not settled (the last " +
           std::to_string(c.settle_samples) + " readings differ by more than " +
           num(c.settle_volume_l) + " L); try again shortly";
  const double added_l = pulse_ms * wp.ml_per_s / 1e6;
  // high_l <= reservoir.capacity_l (config): below the high mark is inside the bucket.
  if (*v + added_l > l.high_l) {
    const auto fits_ms = static_cast<std::int64_t>(std::floor((l.high_l - *v) * 1e6 / wp.ml_per_s));
    return "water " + std::to_string(pulse_ms) + " ms (" + fixed(added_l, 2) +
           " L at water.ml_per_s) would take the " + fixed(*v, 1) +
           " L in the tank past level.high_l " + num(l.high_l) + " L: " +
           (fits_ms >= wp.min_pulse_ms ? "at most " + std::to_string(fits_ms) + " ms fits"
                                       : std::string("no room for the minimum pulse"));
  }
  const std::int64_t hour_left = seconds_ms(l.max_fill_per_hour_s) - fill_ms_last_hour(now);
  if (pulse_ms > hour_left)
    return "water " + std::to_string(pulse_ms) +
           " ms exceeds what is left of level.max_fill_per_hour_s (" + num(l.max_fill_per_hour_s) +
           " s in any hour, manual and automatic fills together): " +
           std::to_string(std::max<std::int64_t>(0, hour_left)) + " ms left";
  return std::nullopt;
}

bool Controller::step_filling(const Now& now, Actions& out) {
  const auto& l = cfg_.level;
  const auto& wp = cfg_.dosing.pumps[index(Pump::water)];
  if (!l.enabled || !vol_.healthy()) {
    finish_fill(now, out, FillOutcome::stopped, "fill stopped: level sensor faulty");
    return true;
  }
  Fill& f = *fill_;
  const auto v = vol_.settled(f.measure_since, cfg_.control.settle_samples,
                              cfg_.control.settle_volume_l);
  if (!v) {
    // A level that never settles (noisy sonar) must not hold the cycle here,
    // where nothing is dosed and manual doses are refused.
    if (now.mono_ms - f.measure_since < seconds_ms(cfg_.control.measure_timeout_s)) return false;
    raise(now, out, "readings_unsettled",
          "level readings did not settle within " + num(cfg_.control.measure_timeout_s) +
              " s while filling (noisy sonar?): fill stopped, no decision");
    finish_fill(now, out, FillOutcome::stopped, "fill stopped: level readings did not settle");
    return true;
  }
  clear(out, "readings_unsettled");
  const std::string at = fixed(*v, 1) + " L after " +
                         fixed(static_cast<double>(f.pumped_ms) / 1000.0, 0) + " s of pumping";
  if (*v >= l.target_l) {
    finish_fill(now, out, FillOutcome::target_reached, "fill finished at " + at);
    return true;
  }
  const double risen = *v - f.start_l;
  struct Lockout {
    FillOutcome outcome;
    const char* alarm;
    std::string why;
  };
  std::optional<Lockout> lockout;
  const std::int64_t attempt_left = seconds_ms(l.max_fill_s) - f.pumped_ms;
  const std::int64_t hour_left = seconds_ms(l.max_fill_per_hour_s) - fill_ms_last_hour(now);
  if (f.pumped_ms >= seconds_ms(l.no_rise_s) && risen < l.min_rise_l)
    lockout = {FillOutcome::no_rise, "fill_no_rise", "volume rose only " + fixed(risen, 2) + " L to " + at +
                                   ": empty supply, leak or stuck level sensor?"};
  else if (attempt_left < wp.min_pulse_ms)
    lockout = {FillOutcome::timeout, "fill_timeout", "target " + num(l.target_l) + " L not reached: " + at +
                                   " (limit " + num(l.max_fill_s) + " s): empty supply or leak?"};
  else if (hour_left < wp.min_pulse_ms)
    lockout = {FillOutcome::hourly_limit, "fill_hourly_limit", "water pump ran " + num(l.max_fill_per_hour_s) +
                                        " s within an hour; at " + at + ": leak?"};
  else if (f.room_ms - f.pumped_ms < wp.min_pulse_ms)
    lockout = {FillOutcome::capacity, "fill_capacity",
               "pumped what the " + num(l.reservoir.capacity_l) + " L bucket holds above the " +
                   fixed(f.start_l, 1) + " L the fill started from, at water.ml_per_s, yet the "
                   "level reads " + at + ": a slow supply (calibrate ml_per_s) or a sonar "
                   "reading low; pumping on could overflow"};
  if (lockout) {
    raise(now, out, lockout->alarm, lockout->why + "; water pump locked out until acknowledged",
          true, Pump::water);
    finish_fill(now, out, lockout->outcome, std::string("fill stopped: ") + lockout->alarm);
    return true;
  }
  const auto estimate = static_cast<std::int64_t>(
      std::ceil((l.target_l - *v) * 1000.0 / wp.ml_per_s * 1000.0));
  const std::int64_t ms =
      std::min({estimate, static_cast<std::int64_t>(wp.max_dose_ms), attempt_left, hour_left,
                day_remaining_ms(Pump::water), f.room_ms - f.pumped_ms});
  if (ms < wp.min_pulse_ms) {
    if (estimate < wp.min_pulse_ms)
      finish_fill(now, out, FillOutcome::target_reached,
                  "fill finished at " + at + " (within one minimum pulse)");
    else
      finish_fill(now, out, FillOutcome::stopped, "fill stopped at " + at + ": water daily cap reached");
    return true;
  }
  send_pulse(now, out, Pump::water, static_cast<int>(ms),
             "fill: " + fixed(*v, 1) + " L -> " + num(l.target_l) + " L", false);
  f.pumped_ms += ms;
  return false;
}

std::optional<double> Controller::plausible_volume(const Now& now, Actions& out,
                                                   std::optional<double> vol) {
  if (!vol) return vol;
  const auto& l = cfg_.level;
  // The grower acknowledged it: the low reading is real (a leak), trust it.
  if (const Alarm* a = open_alarm("level_implausible"); a && a->acked) trusted_volume_.reset();
  if (trusted_volume_) {
    const double hours = static_cast<double>(now.mono_ms - trusted_volume_->at_ms) / 3'600'000.0;
    const double allowed = l.drop_tolerance_l + l.max_drop_l_per_h * hours;
    if (trusted_volume_->volume_l - *vol > allowed) {
      raise(now, out, "level_implausible",
            "volume fell from " + fixed(trusted_volume_->volume_l, 1) + " L to " + fixed(*vol, 1) +
                " L in " + fixed(hours * 60.0, 1) + " min, more than " + fixed(allowed, 1) +
                " L can drain: sonar fault (lost echo, obstruction)? No fill until it reads "
                "plausibly again or this alarm is acknowledged (a real leak)");
      return std::nullopt;
    }
  }
  clear(out, "level_implausible");
  trusted_volume_ = TrustedVolume{*vol, now.mono_ms};
  return vol;
}

void Controller::finish_fill(const Now& now, Actions& out, FillOutcome outcome,
                             std::string detail) {
  const bool pumped = fill_ && fill_->pumped_ms > 0;
  fill_.reset();
  fill_outcome_ = outcome;
  // Fresh water changes pH and TDS: let it mix before the next decision.
  if (pumped)
    enter(now, out, CycleState::mixing, std::move(detail),
          now.mono_ms + seconds_ms(cfg_.level.mix_after_fill_s));
  else
    enter(now, out, CycleState::measuring, std::move(detail));
}

}  // namespace hydro::core
