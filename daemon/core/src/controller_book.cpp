// Bookkeeping: the day's totals, lockouts, and the alarms of conditions.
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

void Controller::roll_day(const Now& now) {
  // The day counted under the offset it began with, and under the present
  // one: it ends when both have moved on, so a TZ that puts midnight sooner
  // cannot reopen the budget (docs/control.md, rule 5).
  const std::int64_t day = std::min(
      local_day(now),
      local_day({now.mono_ms, now.wall_ms, ps_.day_utc_offset_s.value_or(now.utc_offset_s)}));
  if (ps_.day && !ps_.day_utc_offset_s) {  // a state saved before the offset was kept
    ps_.day_utc_offset_s = now.utc_offset_s;
    touch();
  }
  // Only forward: a clock stepped back must not reopen a day's budget.
  if (!ps_.day || day > *ps_.day) {
    ps_.day = local_day(now);
    ps_.day_utc_offset_s = now.utc_offset_s;
    ps_.today = {};
    touch();
  }
  const auto old = std::remove_if(ps_.fills.begin(), ps_.fills.end(), [&](const FillRecord& r) {
    return r.wall_ms <= now.wall_ms - kHourMs;
  });
  if (old != ps_.fills.end()) {
    ps_.fills.erase(old, ps_.fills.end());
    touch();
  }
}

std::int64_t Controller::day_remaining_ms(Pump p) const {
  return std::max<std::int64_t>(0, cfg_.dosing.pumps[index(p)].max_day_ms - ps_.today[index(p)].ms);
}

std::int64_t Controller::fill_ms_last_hour(const Now& now) const {
  std::int64_t sum = 0;
  for (const auto& r : ps_.fills)
    if (r.wall_ms > now.wall_ms - kHourMs) sum += r.ms;
  return sum;
}

const Alarm* Controller::open_alarm(std::string_view code) const {
  const auto it = std::find_if(ps_.alarms.begin(), ps_.alarms.end(),
                               [&](const Alarm& a) { return a.code == code; });
  return it == ps_.alarms.end() ? nullptr : &*it;
}

bool Controller::locked(Pump p) const {
  return std::any_of(ps_.alarms.begin(), ps_.alarms.end(),
                     [&](const Alarm& a) { return alarm_locks(a, p); });
}

bool Controller::decision_sensor_ok(Pump p) const {
  switch (p) {
    case Pump::ph_up:
    case Pump::ph_down: return ph_.healthy();
    case Pump::ab_mix: return tds_.healthy();
    case Pump::water: return vol_.healthy();
  }
  return false;
}

double Controller::temperature_for_compensation() const {
  if (cfg_.sensors.temperature_sensor == TemperatureSensor::fixed)
    return cfg_.sensors.fixed_temperature_c;
  return temp_.value().value_or(cfg_.sensors.fixed_temperature_c);
}

void Controller::raise(const Now& now, Actions& out, const std::string& code, std::string message,
                       bool latched, std::optional<Pump> lockout) {
  for (const auto& a : ps_.alarms)
    if (a.code == code) return;
  Alarm a;
  a.id = ++ps_.last_alarm_id;
  a.code = code;
  a.message = std::move(message);
  a.raised_at_ms = now.wall_ms;
  a.latched = latched;
  a.lockout = lockout;
  out.push_back(AlarmRaised{a.id, a.code, a.message});
  ps_.alarms.push_back(std::move(a));
  touch();
}

void Controller::clear(Actions& out, const std::string& code) {
  auto it = std::find_if(ps_.alarms.begin(), ps_.alarms.end(),
                         [&](const Alarm& a) { return a.code == code && !a.latched; });
  if (it == ps_.alarms.end()) return;
  out.push_back(AlarmCleared{it->id, it->code});
  ps_.alarms.erase(it);
  touch();
}

void Controller::update_condition_alarms(const Now& now, Actions& out) {
  if (!started_) return;
  struct Watched {
    const SensorChannel& ch;
    const char* code;
    const char* label;
    bool used;
  };
  const bool temp_used = cfg_.sensors.temperature_sensor != TemperatureSensor::fixed;
  const Watched watched[] = {
      {ph_, "sensor_ph", "pH sensor", true},
      {tds_, "sensor_tds", "TDS sensor", true},
      {temp_, "sensor_temperature", "temperature sensor", temp_used},
      {vol_, "sensor_volume", "level sensor", cfg_.level.enabled},
  };
  for (const auto& w : watched) {
    if (!w.used) continue;
    if (!w.ch.healthy()) {
      std::string msg = std::string(w.label) + ": " + w.ch.fault_detail();
      if (&w.ch == &temp_)
        msg += "; TDS uses the fixed " + num(cfg_.sensors.fixed_temperature_c) + " °C";
      else
        msg += "; no dosing from it";
      raise(now, out, w.code, std::move(msg));
    } else if (w.ch.value()) {
      clear(out, w.code);
    }
  }
  if (!link_up_ && now.mono_ms - link_down_since_ >= seconds_ms(cfg_.control.link_alarm_s))
    raise(now, out, "link_down", "serial link to the Mega is down: no dosing");
  else if (link_up_)
    clear(out, "link_down");
  if (state_ == CycleState::measuring &&
      now.mono_ms - state_since_ >= seconds_ms(cfg_.control.measure_timeout_s))
    raise(now, out, "readings_unsettled",
          "readings did not settle within " + num(cfg_.control.measure_timeout_s) +
              " s (noisy probe?): no decision");
  else if (state_ == CycleState::paused || state_ == CycleState::link_down)
    clear(out, "readings_unsettled");  // else it clears when the readings settle
  if (cfg_.level.enabled) {
    if (const auto v = vol_.value(); v && *v > cfg_.level.high_l)
      raise(now, out, "level_high",
            "volume " + fixed(*v, 1) + " L above the high mark " + num(cfg_.level.high_l) + " L");
    else if (v)
      clear(out, "level_high");
  }
  update_bottle_alarms(now, out);
}

}  // namespace hydro::core
