// The controller's events, operator commands and the cycle's state machine
// (docs/control.md). Its steps live beside it: controller_dosing.cpp
// (measuring, planning and judging doses), controller_level.cpp (fills) and
// controller_book.cpp (daily totals, lockouts and alarms).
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

const char* to_string(Pump p) { return protocol::name(channel(p)); }

std::optional<Pump> pump_from_string(std::string_view s) {
  for (Pump p : kPumps)
    if (s == to_string(p)) return p;
  return std::nullopt;
}

const char* to_string(CycleState s) {
  switch (s) {
    case CycleState::starting: return "starting";
    case CycleState::idle: return "idle";
    case CycleState::measuring: return "measuring";
    case CycleState::dosing: return "dosing";
    case CycleState::mixing: return "mixing";
    case CycleState::filling: return "filling";
    case CycleState::paused: return "paused";
    case CycleState::link_down: return "link_down";
    case CycleState::sensor_fault: return "sensor_fault";
    case CycleState::lockout: return "lockout";
  }
  return "?";
}

const char* to_string(FillOutcome o) {
  switch (o) {
    case FillOutcome::target_reached: return "target_reached";
    case FillOutcome::timeout: return "timeout";
    case FillOutcome::no_rise: return "no_rise";
    case FillOutcome::hourly_limit: return "hourly_limit";
    case FillOutcome::capacity: return "capacity";
    case FillOutcome::stopped: return "stopped";
  }
  return "?";
}

std::int64_t local_day(const Now& now) {
  return floor_div(floor_div(now.wall_ms, 1000) + now.utc_offset_s, 86400);
}

Controller::Controller(ControllerConfig config, FisFunction fis, PersistentState state)
    : cfg_(std::move(config)),
      fis_(std::move(fis)),
      ps_(std::move(state)),
      ph_(cfg_.sensors.ph_limits, cfg_.sensors.filter, "pH"),
      tds_(cfg_.sensors.tds_limits, cfg_.sensors.filter, "ppm"),
      temp_(cfg_.sensors.temperature_limits, cfg_.sensors.filter, "°C"),
      vol_(cfg_.sensors.volume_limits, cfg_.sensors.filter, "L"),
      ph_drift_(kDriftNoisePh, cfg_.control.drift_memory_days, kDriftPriorMeanPh, kDriftPriorWavePh),
      tds_drift_(kDriftNoisePpm, cfg_.control.drift_memory_days, kDriftPriorMeanPpm, kDriftPriorWavePpm) {}

Actions Controller::on_start(const Now& now, const std::vector<PendingDose>& pending) {
  Actions out;
  started_ = true;
  roll_day(now);
  // Ids at or below the persisted last_dose_id were counted before they were
  // sent; the others count, in whatever order the app lists them.
  const std::int64_t counted_up_to = ps_.last_dose_id;
  for (const auto& d : pending) {
    if (d.dose_id <= counted_up_to) continue;
    ps_.last_dose_id = std::max(ps_.last_dose_id, d.dose_id);
    if (local_day(Now{0, d.wall_ms, ps_.day_utc_offset_s.value_or(now.utc_offset_s)}) == ps_.day) {
      ps_.today[index(d.pump)].ms += d.pulse_ms;
      ps_.today[index(d.pump)].ml += d.volume_ml;
    }
    if (d.pump == Pump::water && d.pulse_ms > 0) {
      ps_.fills.push_back({d.wall_ms, d.pulse_ms});
      ps_.water_l += d.volume_ml / 1000.0;
    }
    count_bottle(Now{now.mono_ms, d.wall_ms, now.utc_offset_s}, d.pump, d.volume_ml);
    touch();
  }
  // The use per day counts from here: no dose before it was seen.
  for (auto& b : ps_.bottles)
    if (!b.use_since_ms) {
      b.use_since_ms = now.wall_ms;
      touch();
    }
  samples_expected_since_ = now.mono_ms;
  link_down_since_ = now.mono_ms;
  advance(now, out);
  return out;
}

Actions Controller::on_sample(const Now& now, const RawSample& raw) {
  Actions out;
  const auto& s = cfg_.sensors;
  last_sample_ms_ = now.mono_ms;
  // Temperature first: TDS compensation and the speed of sound use it.
  if (s.temperature_sensor != TemperatureSensor::fixed) {
    const auto v = volts_of(raw.temp_adc, s.vref_v);
    temp_.add(now.mono_ms, v ? std::optional(temperature_c_from_volts(s.temperature_sensor, *v))
                             : std::nullopt);
  }
  const double t = temperature_for_compensation();
  ph_v_ = volts_of(raw.ph_adc, s.vref_v);
  ph_.add(now.mono_ms, ph_v_ ? std::optional(ph_from_volts(s.ph, *ph_v_)) : std::nullopt);
  tds_v_ = volts_of(raw.tds_adc, s.vref_v);
  tds_.add(now.mono_ms,
           tds_v_ ? std::optional(tds_ppm_from_volts(*tds_v_, t, s.tds_k)) : std::nullopt);
  if (cfg_.level.enabled) {
    std::optional<double> volume;
    if (raw.echo_us && *raw.echo_us > 0)
      volume = volume_l_from_distance(
          cfg_.level.reservoir, distance_cm_from_echo(*raw.echo_us, s.sound_speed, s.us_per_cm, t));
    vol_.add(now.mono_ms, volume);
    // Stop a fill chunk early rather than overflow: the chunk length is only an estimate.
    const auto v = vol_.value();
    if (state_ == CycleState::filling && inflight_ && inflight_->pump == Pump::water && v &&
        *v >= cfg_.level.target_l) {
      out.push_back(SendStop{"fill: target " + num(cfg_.level.target_l) + " L reached"});
      inflight_.reset();
      fill_->measure_since = now.mono_ms;
    }
    // A manual fill stops at the high mark as an automatic one stops at the target.
    if (inflight_ && inflight_->manual && inflight_->pump == Pump::water && v &&
        *v >= cfg_.level.high_l) {
      out.push_back(SendStop{"manual water: high mark " + num(cfg_.level.high_l) + " L reached"});
      inflight_.reset();
    }
  }
  advance(now, out);
  return out;
}

Actions Controller::on_link(const Now& now, bool up) {
  Actions out;
  if (up != link_up_) {
    link_up_ = up;
    if (up)
      samples_expected_since_ = now.mono_ms;
    else
      link_down_since_ = now.mono_ms;
  }
  advance(now, out);
  return out;
}

Actions Controller::on_pulse_accepted(const Now& now, std::int64_t dose_id) {
  Actions out;
  if (inflight_ && inflight_->dose_id == dose_id) inflight_->accepted_ms = now.mono_ms;
  advance(now, out);
  return out;
}

Actions Controller::on_pulse_rejected(const Now& now, std::int64_t dose_id,
                                      const std::string& reason, Refusal by) {
  Actions out;
  if (inflight_ && inflight_->dose_id == dose_id) {
    const Inflight f = *inflight_;
    inflight_.reset();
    auto& total = ps_.today[index(f.pump)];
    total.ms = std::max<std::int64_t>(0, total.ms - f.pulse_ms);
    total.ml = std::max(0.0, total.ml - f.volume_ml);
    count_bottle(now, f.pump, -f.volume_ml);  // nothing left the bottle
    if (f.pump == Pump::water) {
      ps_.water_l = std::max(0.0, ps_.water_l - f.volume_ml / 1000.0);
      if (!ps_.fills.empty()) ps_.fills.pop_back();
      if (fill_) fill_->pumped_ms -= f.pulse_ms;
    }
    if (effect_) effect_->dosed[index(f.pump)] = false;
    touch();
    // A refusal means the plan and the firmware (or the disk) disagree:
    // stop this cycle's remaining doses and tell the grower.
    queue_.clear();
    if (by != Refusal::cancelled)
      raise(now, out, "pulse_rejected",
            std::string(by == Refusal::firmware ? "firmware refused PULSE "
                                                : "hydrod did not send PULSE ") +
                to_string(f.pump) + " " + std::to_string(f.pulse_ms) + " ms: " + reason,
            true);
    if (state_ == CycleState::filling) finish_fill(now, out, FillOutcome::stopped, "water pulse refused: " + reason);
  }
  advance(now, out);
  return out;
}

Actions Controller::on_pulse_done(const Now& now, Pump pump, int pulse_ms, DoneEnd end) {
  Actions out;
  const bool ours = inflight_ && inflight_->pump == pump && inflight_->accepted_ms;
  // A DONE of an earlier pulse of this pump, given up on after the grace
  // period, may still arrive: only one after the OK and of the length asked
  // for ends this pulse. A pulse cut short by our STOP (pause) ends it too:
  // the relay is off, and waiting for the grace period would refuse manual
  // doses as busy for up to pulse + 3 s. Other short pulses end by the grace
  // period.
  if (ours && (end == DoneEnd::stop || std::abs(pulse_ms - inflight_->pulse_ms) <= kDoneToleranceMs)) {
    inflight_.reset();
    if (fill_ && pump == Pump::water) fill_->measure_since = now.mono_ms;
  } else {
    ++unmatched_done_;
    constexpr MonoMs kReportEvery = 60'000;
    if (!unmatched_done_reported_ms_ || now.mono_ms - *unmatched_done_reported_ms_ >= kReportEvery) {
      const auto more = unmatched_done_ - unmatched_done_reported_ - 1;
      std::string what = std::string("DONE ") + to_string(pump) + " " + std::to_string(pulse_ms) +
                         " ms ignored: " +
                         (inflight_ ? "not the " + std::to_string(inflight_->pulse_ms) + " ms " +
                                          to_string(inflight_->pump) + " pulse in flight"
                                    : std::string("no pulse in flight"));
      if (more > 0) what += " (" + std::to_string(more) + " more ignored in the last minute)";
      out.push_back(CycleEvent{state_, state_, std::move(what)});
      unmatched_done_reported_ = unmatched_done_;
      unmatched_done_reported_ms_ = now.mono_ms;
    }
  }
  advance(now, out);
  return out;
}

Actions Controller::on_tick(const Now& now) {
  Actions out;
  if (started_ && link_up_) {
    const MonoMs stale = seconds_ms(cfg_.sensors.stale_s);
    ph_.check_stale(now.mono_ms, samples_expected_since_, stale);
    tds_.check_stale(now.mono_ms, samples_expected_since_, stale);
    if (cfg_.sensors.temperature_sensor != TemperatureSensor::fixed)
      temp_.check_stale(now.mono_ms, samples_expected_since_, stale);
    if (cfg_.level.enabled) vol_.check_stale(now.mono_ms, samples_expected_since_, stale);
  }
  advance(now, out);
  return out;
}

std::optional<std::string> Controller::manual_check(const Now& now, Pump pump, int pulse_ms) const {
  const char* name = to_string(pump);
  const auto& pc = cfg_.dosing.pumps[index(pump)];
  if (!started_) return "controller not started";
  if (!link_up_) return "serial link is down";
  if (inflight_)
    return std::string("busy: a ") + to_string(inflight_->pump) + " pulse is in progress";
  if (state_ == CycleState::filling) return "busy: the reservoir is being filled";
  for (const auto& a : ps_.alarms)
    if (alarm_locks(a, pump))
      return std::string(name) + " is locked out by alarm " + std::to_string(a.id) + " (" +
             a.code + "); acknowledge it first";
  if (pulse_ms < pc.min_pulse_ms)
    return std::to_string(pulse_ms) + " ms is below the minimum pulse of " +
           std::to_string(pc.min_pulse_ms) + " ms for " + name;
  if (pulse_ms > pc.max_dose_ms)
    return std::to_string(pulse_ms) + " ms exceeds the per-dose cap of " +
           std::to_string(pc.max_dose_ms) + " ms for " + name;
  if (pulse_ms > day_remaining_ms(pump))
    return std::to_string(pulse_ms) + " ms exceeds what is left of today's cap for " + name +
           " (" + std::to_string(day_remaining_ms(pump)) + " ms)";
  if (pump == Pump::water) return manual_water_check(now, pulse_ms);
  // A dose's effect scales with the volume: with the level sensor in use
  // but faulty or implausible, the tank may hold far less than the caps were
  // set for. Before its first reading nothing says so (a start).
  if (cfg_.level.enabled)
    if (auto why = volume_untrusted(false))
      return std::string(name) + " refused: the volume is unknown (" + *why +
             "), and a dose's effect depends on it";
  return std::nullopt;
}

Controller::CommandResult Controller::manual_dose(const Now& now, Pump pump, int pulse_ms) {
  roll_day(now);
  if (auto err = manual_check(now, pump, pulse_ms)) return {false, *err, {}};
  Actions out;
  send_pulse(now, out, pump, pulse_ms, "manual", true);
  // A manual dose spoils the effect check of the automatic dose before it.
  effect_.reset();
  advance(now, out);
  return {true, {}, std::move(out)};
}

Controller::CommandResult Controller::manual_dose_ml(const Now& now, Pump pump, double volume_ml) {
  if (!std::isfinite(volume_ml) || volume_ml <= 0)
    return {false, "volume must be a positive number of mL", {}};
  const double ms = volume_ml / cfg_.dosing.pumps[index(pump)].ml_per_s * 1000.0;
  if (ms > 1e9) return {false, "volume is far beyond any cap", {}};
  return manual_dose(now, pump, static_cast<int>(std::lround(ms)));
}

Controller::CommandResult Controller::pause(const Now& now) {
  Actions out;
  if (!ps_.paused) {
    ps_.paused = true;
    touch();
    if (inflight_) out.push_back(SendStop{"paused by operator"});
  }
  advance(now, out);
  return {true, {}, std::move(out)};
}

Controller::CommandResult Controller::resume(const Now& now) {
  Actions out;
  if (ps_.paused) {
    ps_.paused = false;
    touch();
  }
  advance(now, out);
  return {true, {}, std::move(out)};
}

Controller::CommandResult Controller::ack_alarm(const Now& now, std::int64_t alarm_id) {
  auto it = std::find_if(ps_.alarms.begin(), ps_.alarms.end(),
                         [&](const Alarm& a) { return a.id == alarm_id; });
  if (it == ps_.alarms.end())
    return {false, "no open alarm with id " + std::to_string(alarm_id), {}};
  Actions out;
  if (it->latched) {
    if (it->lockout) {
      ps_.no_effect[index(*it->lockout)] = 0;
      // Released means mended (a new bottle, a cleared pump): what the
      // failed doses taught is no longer true.
      if (is_dosing_pump(*it->lockout)) {
        ps_.response.doses[index(*it->lockout)].clear();
        ps_.bottles[index(*it->lockout)].dry_doses = 0;
      }
    }
    out.push_back(AlarmCleared{it->id, it->code});
    ps_.alarms.erase(it);
  } else {
    it->acked = true;
  }
  touch();
  advance(now, out);
  return {true, {}, std::move(out)};
}

Controller::CommandResult Controller::set_band(const Now& now, const BandChange& c) {
  Band b = band();
  if (c.ph_min) b.ph_min = *c.ph_min;
  if (c.ph_max) b.ph_max = *c.ph_max;
  if (c.tds_min_ppm) b.tds_min_ppm = *c.tds_min_ppm;
  if (c.tds_max_ppm) b.tds_max_ppm = *c.tds_max_ppm;
  const auto scale = cfg_.sensors.tds_scale;
  if (c.ec_min_ms_cm) b.tds_min_ppm = conductivity::ppm_from_ec_ms_cm(*c.ec_min_ms_cm, scale);
  if (c.ec_max_ms_cm) b.tds_max_ppm = conductivity::ppm_from_ec_ms_cm(*c.ec_max_ms_cm, scale);
  if (auto err = validate_band(b, cfg_.sensors)) return {false, *err, {}};
  ps_.band = b;
  touch();
  Actions out;
  out.push_back(CycleEvent{state_, state_,
                           "band set to pH " + num(b.ph_min) + "-" + num(b.ph_max) + ", TDS " +
                               num(b.tds_min_ppm) + "-" + num(b.tds_max_ppm) + " ppm"});
  advance(now, out);
  return {true, {}, std::move(out)};
}

Actions Controller::reconfigure(const Now& now, ControllerConfig config) {
  cfg_ = std::move(config);
  ph_ = SensorChannel(cfg_.sensors.ph_limits, cfg_.sensors.filter, "pH");
  tds_ = SensorChannel(cfg_.sensors.tds_limits, cfg_.sensors.filter, "ppm");
  temp_ = SensorChannel(cfg_.sensors.temperature_limits, cfg_.sensors.filter, "°C");
  vol_ = SensorChannel(cfg_.sensors.volume_limits, cfg_.sensors.filter, "L");
  samples_expected_since_ = now.mono_ms;
  Actions out;
  if (started_) {
    // A pulse in flight runs to its end (the firmware times it); everything
    // planned is decided again under the new config.
    queue_.clear();
    effect_.reset();
    fill_.reset();
    if (state_ != CycleState::link_down && state_ != CycleState::paused)
      enter(now, out, CycleState::measuring, "config reloaded");
  }
  advance(now, out);
  return out;
}

void Controller::advance(const Now& now, Actions& out) {
  roll_day(now);
  // Each step makes at most one transition; a handful settle any event.
  for (int i = 0; i < 8 && step(now, out); ++i) {
  }
  update_condition_alarms(now, out);
}

void Controller::enter(const Now& now, Actions& out, CycleState to, std::string detail,
                       std::optional<MonoMs> deadline) {
  const CycleState from = state_;
  out.push_back(CycleEvent{from, to, detail});
  state_ = to;
  detail_ = std::move(detail);
  state_since_ = now.mono_ms;
  deadline_ = deadline;
  // Every way out of `filling` closes the fill (a pause or a lost link too),
  // so the app's fill record can never be left open.
  if (to == CycleState::filling && from != CycleState::filling) {
    out.push_back(FillStarted{fill_ ? std::optional(fill_->start_l) : vol_.value(), detail_});
  } else if (from == CycleState::filling && to != CycleState::filling) {
    out.push_back(FillFinished{fill_outcome_, vol_.value(), detail_});
    fill_outcome_ = FillOutcome::stopped;
  }
}

void Controller::abort_cycle() {
  // A pulse in flight is already counted; the firmware times it, and its
  // failsafe stops every relay when the host goes silent.
  inflight_.reset();
  queue_.clear();
  effect_.reset();
  fill_.reset();
}

bool Controller::step(const Now& now, Actions& out) {
  if (!started_) return false;
  if (!link_up_) {
    if (state_ == CycleState::link_down) return false;
    abort_cycle();
    enter(now, out, CycleState::link_down, "serial link down: no dosing");
    return true;
  }
  if (inflight_ &&
      now.mono_ms >= inflight_->sent_ms + inflight_->pulse_ms + cfg_.dosing.done_grace_ms) {
    out.push_back(CycleEvent{state_, state_,
                             std::string("no DONE for ") + to_string(inflight_->pump) + " " +
                                 std::to_string(inflight_->pulse_ms) +
                                 " ms; assuming the firmware finished it"});
    if (fill_ && inflight_->pump == Pump::water) fill_->measure_since = now.mono_ms;
    inflight_.reset();
  }
  if (ps_.paused) {
    if (state_ == CycleState::paused) return false;
    abort_cycle();
    enter(now, out, CycleState::paused, "paused by operator");
    return true;
  }
  if (inflight_) return false;
  switch (state_) {
    case CycleState::starting:
    case CycleState::link_down:
    case CycleState::paused:
      enter(now, out, CycleState::measuring,
            state_ == CycleState::paused ? "resumed" : "link up: waiting for fresh readings");
      return true;
    case CycleState::measuring: return step_measuring(now, out);
    case CycleState::dosing: return step_dosing(now, out);
    case CycleState::mixing:
      if (deadline_ && now.mono_ms < *deadline_) return false;
      enter(now, out, CycleState::measuring, "mixing done");
      return true;
    case CycleState::filling: return step_filling(now, out);
    case CycleState::idle:
    case CycleState::lockout:
    case CycleState::sensor_fault: return step_waiting(now, out);
  }
  return false;
}

bool Controller::step_waiting(const Now& now, Actions& out) {
  if (state_ == CycleState::sensor_fault) {
    if (!ph_.healthy() && !tds_.healthy() && !fill_needed()) return false;
    enter(now, out, CycleState::measuring, "a sensor is usable again");
    return true;
  }
  // The level is watched between measurements too.
  if (fill_needed()) {
    enter(now, out, CycleState::measuring, "volume below the low mark");
    return true;
  }
  if (deadline_ && now.mono_ms < *deadline_) return false;
  enter(now, out, CycleState::measuring, "recheck");
  return true;
}

}  // namespace hydro::core
