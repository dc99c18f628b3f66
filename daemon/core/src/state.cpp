// JSON of PersistentState and Status, and the status snapshot itself.
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "hydro/core/controller.hpp"
#include "hydro/common/time_text.hpp"

namespace hydro::core {

using time_text::iso8601_utc;

using nlohmann::json;

namespace {

const char* to_string(PhDirection d) {
  switch (d) {
    case PhDirection::none: return "none";
    case PhDirection::up: return "up";
    case PhDirection::down: return "down";
  }
  return "none";
}

[[noreturn]] void bad(const std::string& path, const std::string& what) {
  throw std::runtime_error("persistent state: " + path + ": " + what);
}

const json& field(const json& o, const std::string& path, const char* key) {
  if (!o.is_object()) bad(path, "must be an object");
  const auto it = o.find(key);
  if (it == o.end()) bad(path + "." + key, "is missing");
  return *it;
}

std::int64_t get_int(const json& o, const std::string& path, const char* key) {
  const json& v = field(o, path, key);
  if (!v.is_number_integer()) bad(path + "." + key, "must be an integer");
  return v.get<std::int64_t>();
}
double get_double(const json& o, const std::string& path, const char* key) {
  const json& v = field(o, path, key);
  if (!v.is_number()) bad(path + "." + key, "must be a number");
  return v.get<double>();
}
bool get_bool(const json& o, const std::string& path, const char* key) {
  const json& v = field(o, path, key);
  if (!v.is_boolean()) bad(path + "." + key, "must be a boolean");
  return v.get<bool>();
}
std::string get_string(const json& o, const std::string& path, const char* key) {
  const json& v = field(o, path, key);
  if (!v.is_string()) bad(path + "." + key, "must be a string");
  return v.get<std::string>();
}
Pump get_pump(const json& o, const std::string& path, const char* key) {
  const auto name = get_string(o, path, key);
  const auto p = pump_from_string(name);
  if (!p) bad(path + "." + key, "unknown pump \"" + name + "\"");
  return *p;
}
const json& get_array(const json& o, const std::string& path, const char* key) {
  const json& v = field(o, path, key);
  if (!v.is_array()) bad(path + "." + key, "must be an array");
  return v;
}

json band_json(const Band& b) {
  return {{"ph_min", b.ph_min},
          {"ph_max", b.ph_max},
          {"tds_min_ppm", b.tds_min_ppm},
          {"tds_max_ppm", b.tds_max_ppm}};
}

// The learned response: each dose must be one the model could have learned
// from (a move in the pump's direction, a pulse the firmware accepts), or
// the next dose would be planned on garbage.
void read_response(const json& r, double water_l, ResponseState& out) {
  for (Pump p : {Pump::ph_up, Pump::ph_down, Pump::ab_mix}) {
    const std::string path = std::string("response.") + to_string(p);
    const json& doses = get_array(r, "response", to_string(p));
    if (doses.size() > kMaxObservations)
      bad(path, "holds more than " + std::to_string(kMaxObservations) + " doses");
    for (std::size_t i = 0; i < doses.size(); ++i) {
      const std::string at = path + "[" + std::to_string(i) + "]";
      DoseObservation o;
      o.before = get_double(doses[i], at, "before");
      o.after = get_double(doses[i], at, "after");
      const auto ms = get_int(doses[i], at, "pulse_ms");
      o.pulse_ms = static_cast<int>(std::clamp<std::int64_t>(ms, -1, 1000000));
      o.volume_l = get_double(doses[i], at, "volume_l");
      o.wall_ms = get_int(doses[i], at, "wall_ms");
      // Absent in states written before refills kept the bottles.
      if (const auto t = doses[i].find("previous_tank"); t != doses[i].end()) {
        if (!t->is_boolean()) bad(at + ".previous_tank", "must be true or false");
        o.previous_tank = t->get<bool>();
      }
      // Absent in states written before top-ups were counted: none since.
      o.water_l = water_l;
      if (doses[i].contains("water_l")) {
        o.water_l = get_double(doses[i], at, "water_l");
        if (!(o.water_l >= 0) || o.water_l > water_l) bad(at + ".water_l", "must be within 0..water_l");
      }
      if (auto err = validate_observation(p, o)) bad(at, *err);
      out.doses[index(p)].push_back(o);
    }
  }
}

json opt(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }

// Absent in states written before the bottles were known: nothing stated.
void read_bottles(const json& j, std::array<BottleState, kDosingPumpCount>& out) {
  for (Pump p : {Pump::ph_up, Pump::ph_down, Pump::ab_mix}) {
    const std::string path = std::string("bottles.") + to_string(p);
    const json& b = field(j, "bottles", to_string(p));
    BottleState& s = out[index(p)];
    if (!field(b, path, "size_ml").is_null()) {
      const double size = get_double(b, path, "size_ml");
      if (!(size > 0)) bad(path + ".size_ml", "must be positive");
      s.size_ml = size;
    }
    s.remaining_ml = get_double(b, path, "remaining_ml");
    if (!(s.remaining_ml >= 0) || (s.size_ml && s.remaining_ml > *s.size_ml))
      bad(path + ".remaining_ml", "must be within 0..size_ml");
    const auto dry = get_int(b, path, "dry_doses");
    if (dry < 0 || dry > 1000) bad(path + ".dry_doses", "must be within 0..1000");
    s.dry_doses = static_cast<int>(dry);
    const json& use = get_array(b, path, "use");
    if (use.size() > kBottleUseWindowH) bad(path + ".use", "holds more hours than the window");
    for (std::size_t i = 0; i < use.size(); ++i) {
      const std::string at = path + ".use[" + std::to_string(i) + "]";
      UseBucket u{get_int(use[i], at, "hour"), get_double(use[i], at, "ml")};
      if (!(u.ml >= 0)) bad(at + ".ml", "must not be negative");
      s.use.push_back(u);
    }
    if (!field(b, path, "use_since_ms").is_null()) s.use_since_ms = get_int(b, path, "use_since_ms");
  }
}

}  // namespace

json to_json(const PersistentState& s) {
  json today = json::object(), no_effect = json::object();
  for (Pump p : kPumps) {
    today[to_string(p)] = {{"ms", s.today[index(p)].ms}, {"ml", s.today[index(p)].ml}};
    no_effect[to_string(p)] = s.no_effect[index(p)];
  }
  json alarms = json::array();
  for (const auto& a : s.alarms)
    alarms.push_back({{"id", a.id},
                      {"code", a.code},
                      {"message", a.message},
                      {"raised_at_ms", a.raised_at_ms},
                      {"acked", a.acked},
                      {"latched", a.latched},
                      {"lockout", a.lockout ? json(to_string(*a.lockout)) : json(nullptr)}});
  json fills = json::array();
  for (const auto& f : s.fills) fills.push_back({{"wall_ms", f.wall_ms}, {"ms", f.ms}});
  json response = json::object();
  for (Pump p : {Pump::ph_up, Pump::ph_down, Pump::ab_mix}) {
    json doses = json::array();
    for (const auto& o : s.response.doses[index(p)])
      doses.push_back({{"before", o.before},
                       {"after", o.after},
                       {"pulse_ms", o.pulse_ms},
                       {"volume_l", o.volume_l},
                       {"wall_ms", o.wall_ms},
                       {"previous_tank", o.previous_tank},
                       {"water_l", o.water_l}});
    response[to_string(p)] = doses;
  }
  json bottles = json::object();
  for (Pump p : {Pump::ph_up, Pump::ph_down, Pump::ab_mix}) {
    const auto& b = s.bottles[index(p)];
    json use = json::array();
    for (const auto& u : b.use) use.push_back({{"hour", u.hour}, {"ml", u.ml}});
    bottles[to_string(p)] = {{"size_ml", opt(b.size_ml)},
                             {"remaining_ml", b.remaining_ml},
                             {"dry_doses", b.dry_doses},
                             {"use", use},
                             {"use_since_ms", b.use_since_ms ? json(*b.use_since_ms) : json(nullptr)}};
  }
  return {{"version", 2},
          {"day", s.day ? json(*s.day) : json(nullptr)},
          {"day_utc_offset_s", s.day_utc_offset_s ? json(*s.day_utc_offset_s) : json(nullptr)},
          {"today", today},
          {"last_dose_id", s.last_dose_id},
          {"last_alarm_id", s.last_alarm_id},
          {"alarms", alarms},
          {"no_effect", no_effect},
          {"last_ph_direction", to_string(s.last_ph_direction)},
          {"fills", fills},
          {"paused", s.paused},
          {"band", s.band ? band_json(*s.band) : json(nullptr)},
          {"response", response},
          {"last_ph_dose_ms", s.last_ph_dose_ms ? json(*s.last_ph_dose_ms) : json(nullptr)},
          {"bottles", bottles},
          {"water_l", s.water_l}};
}

PersistentState persistent_state_from_json(const json& j) {
  const std::string root = "(root)";
  // Version 1 had no learned response: it loads with nothing learned.
  const auto version = get_int(j, root, "version");
  if (version != 1 && version != 2) bad("version", "unsupported (expected 1 or 2)");
  PersistentState s;
  if (const json& d = field(j, root, "day"); !d.is_null()) s.day = get_int(j, root, "day");
  // Absent in files written before it: the day then rolls on the present offset alone.
  if (j.contains("day_utc_offset_s") && !j["day_utc_offset_s"].is_null()) {
    const auto offset_s = get_int(j, root, "day_utc_offset_s");
    if (offset_s < -kMaxUtcOffsetS || offset_s > kMaxUtcOffsetS)
      bad("day_utc_offset_s", "must be within +-" + std::to_string(kMaxUtcOffsetS) + " s");
    s.day_utc_offset_s = static_cast<std::int32_t>(offset_s);
  }
  const json& today = field(j, root, "today");
  const json& no_effect = field(j, root, "no_effect");
  for (Pump p : kPumps) {
    const std::string path = std::string("today.") + to_string(p);
    const json& t = field(today, "today", to_string(p));
    s.today[index(p)].ms = get_int(t, path, "ms");
    s.today[index(p)].ml = get_double(t, path, "ml");
    // Checked as int64 before it is narrowed: 4294967297 must not load as 1.
    const std::int64_t misses = get_int(no_effect, "no_effect", to_string(p));
    // A negative total would hand out budget beyond the daily cap.
    if (s.today[index(p)].ms < 0) bad(path + ".ms", "must not be negative");
    if (!(s.today[index(p)].ml >= 0)) bad(path + ".ml", "must not be negative");
    if (misses < 0) bad(std::string("no_effect.") + to_string(p), "must not be negative");
    if (misses > std::numeric_limits<int>::max())
      bad(std::string("no_effect.") + to_string(p),
          "got " + std::to_string(misses) + ", above " + std::to_string(std::numeric_limits<int>::max()));
    s.no_effect[index(p)] = static_cast<int>(misses);
  }
  s.last_dose_id = get_int(j, root, "last_dose_id");
  s.last_alarm_id = get_int(j, root, "last_alarm_id");
  const json& alarms = get_array(j, root, "alarms");
  for (std::size_t i = 0; i < alarms.size(); ++i) {
    const std::string path = "alarms[" + std::to_string(i) + "]";
    const json& a = alarms[i];
    Alarm al;
    al.id = get_int(a, path, "id");
    al.code = get_string(a, path, "code");
    al.message = get_string(a, path, "message");
    al.raised_at_ms = get_int(a, path, "raised_at_ms");
    al.acked = get_bool(a, path, "acked");
    al.latched = get_bool(a, path, "latched");
    if (!field(a, path, "lockout").is_null()) al.lockout = get_pump(a, path, "lockout");
    if (al.id > s.last_alarm_id) bad(path + ".id", "is above last_alarm_id");
    s.alarms.push_back(std::move(al));
  }
  const auto dir = get_string(j, root, "last_ph_direction");
  if (dir == "up")
    s.last_ph_direction = PhDirection::up;
  else if (dir == "down")
    s.last_ph_direction = PhDirection::down;
  else if (dir != "none")
    bad("last_ph_direction", "must be none, up or down");
  const json& fills = get_array(j, root, "fills");
  for (std::size_t i = 0; i < fills.size(); ++i) {
    const std::string path = "fills[" + std::to_string(i) + "]";
    s.fills.push_back({get_int(fills[i], path, "wall_ms"), get_int(fills[i], path, "ms")});
  }
  s.paused = get_bool(j, root, "paused");
  if (const json& b = field(j, root, "band"); !b.is_null()) {
    Band band{get_double(b, "band", "ph_min"), get_double(b, "band", "ph_max"),
              get_double(b, "band", "tds_min_ppm"), get_double(b, "band", "tds_max_ppm")};
    if (auto err = validate_band(band)) bad("band", *err);
    s.band = band;
  }
  // Absent in states written before top-ups were counted.
  if (j.contains("water_l")) {
    s.water_l = get_double(j, root, "water_l");
    if (!(s.water_l >= 0) || !std::isfinite(s.water_l)) bad("water_l", "must be a finite number >= 0");
  }
  if (version >= 2) {
    read_response(field(j, root, "response"), s.water_l, s.response);
    if (const json& t = field(j, root, "last_ph_dose_ms"); !t.is_null())
      s.last_ph_dose_ms = get_int(j, root, "last_ph_dose_ms");
  }
  if (j.contains("bottles")) read_bottles(j["bottles"], s.bottles);
  return s;
}

Status Controller::status(const Now& now, Detail detail) const {
  Status s;
  const bool temp_sensor = cfg_.sensors.temperature_sensor != TemperatureSensor::fixed;
  s.ph = ph_.value();
  s.tds_ppm = tds_.value();
  s.temperature_c = temp_sensor ? temp_.value() : std::optional(cfg_.sensors.fixed_temperature_c);
  if (cfg_.level.enabled) s.volume_l = vol_.value();
  if (last_sample_ms_)
    s.readings_age_s = static_cast<double>(now.mono_ms - *last_sample_ms_) / 1000.0;
  s.ph_v = ph_v_;
  s.tds_v = tds_v_;
  for (Pump p : kPumps) {
    auto& ps = s.pumps[index(p)];
    ps.today = ps_.today[index(p)];
    ps.max_day_ms = cfg_.dosing.pumps[index(p)].max_day_ms;
    ps.locked_out = locked(p);
    if (inflight_ && inflight_->pump == p && inflight_->accepted_ms) {
      const auto left = inflight_->pulse_ms - (now.mono_ms - *inflight_->accepted_ms);
      ps.remaining_ms = static_cast<int>(std::max<std::int64_t>(0, left));
      ps.on = ps.remaining_ms > 0;
    }
  }
  s.cycle_state = state_;
  s.cycle_detail = detail_;
  if (deadline_)
    s.next_step_in_s = static_cast<double>(std::max<MonoMs>(0, *deadline_ - now.mono_ms)) / 1000.0;
  else if (inflight_)
    s.next_step_in_s = static_cast<double>(std::max<MonoMs>(
                           0, inflight_->sent_ms + inflight_->pulse_ms - now.mono_ms)) /
                       1000.0;
  s.paused = ps_.paused;
  s.band = band();
  s.band_source = ps_.band ? "operator" : profile_band_ ? "profile" : "config";
  s.tds_scale = cfg_.sensors.tds_scale;
  const std::array<const SensorChannel*, kSensorCount> channels{&ph_, &tds_, &temp_, &vol_};
  const std::array<bool, kSensorCount> used{true, true, temp_sensor, cfg_.level.enabled};
  for (Sensor sensor : kSensors) {
    const auto i = index(sensor);
    auto& out = s.sensors[i];
    out.used = used[i];
    if (!out.used) continue;
    out.value = channels[i]->value();
    out.fault = channels[i]->fault();
    out.detail = channels[i]->fault_detail();
  }
  s.alarms = ps_.alarms;
  s.alarm_active = std::any_of(s.alarms.begin(), s.alarms.end(),
                               [](const Alarm& a) { return !a.acked; });
  s.unmatched_done = unmatched_done_;
  for (Pump p : {Pump::ph_up, Pump::ph_down, Pump::ab_mix}) s.bottles[index(p)] = bottle_status(now, p);
  if (detail == Detail::full) fill_response_status(now, s);
  if (cfg_.control.adaptive) {  // a 3x3 solve each: cheap enough for every status
    s.ph_drift = ph_drift_.mean();
    s.tds_drift = tds_drift_.mean();
  }
  return s;
}

json to_json(const Status& s) {
  json pumps = json::object(), today = json::object(), locked = json::array();
  for (Pump p : kPumps) {
    const auto& ps = s.pumps[index(p)];
    pumps[to_string(p)] = {{"on", ps.on}, {"remaining_ms", ps.remaining_ms}};
    today[to_string(p)] = {{"ms", ps.today.ms}, {"ml", ps.today.ml}, {"max_ms", ps.max_day_ms}};
    if (ps.locked_out) locked.push_back(to_string(p));
  }
  json alarms = json::array();
  for (const auto& a : s.alarms)
    alarms.push_back({{"id", a.id},
                      {"code", a.code},
                      {"message", a.message},
                      {"raised_at", iso8601_utc(a.raised_at_ms)},
                      {"acked", a.acked},
                      {"latched", a.latched},
                      {"lockout", a.lockout ? json(to_string(*a.lockout)) : json(nullptr)}});
  json sensors = json::object();
  for (Sensor sensor : kSensors) {
    const auto& st = s.sensors[index(sensor)];
    sensors[to_string(sensor)] = {{"value", opt(st.value)},
                                  {"fault", st.used ? to_string(st.fault) : "unused"},
                                  {"detail", st.detail}};
  }
  sensors["ph"]["volts"] = opt(s.ph_v);
  sensors["tds"]["volts"] = opt(s.tds_v);
  using conductivity::ec_ms_cm_from_ppm;
  json band = band_json(s.band);
  band["ec_min_ms_cm"] = ec_ms_cm_from_ppm(s.band.tds_min_ppm, s.tds_scale);
  band["ec_max_ms_cm"] = ec_ms_cm_from_ppm(s.band.tds_max_ppm, s.tds_scale);
  band["source"] = s.band_source;
  json response = json::object();
  for (Pump p : {Pump::ph_up, Pump::ph_down, Pump::ab_mix}) {
    const auto& r = s.response[index(p)];
    response[to_string(p)] = {{"doses", r.doses},
                              {p == Pump::ab_mix ? "ppm_per_ms" : "ph_per_ms", r.per_ms},
                              {"uncertainty_pct", r.uncertainty_pct},
                              {"at", r.at},
                              {"volume_l", r.volume_l}};
  }
  json last = nullptr;
  if (const auto& l = s.last_shaping)
    last = {{"pump", to_string(l->pump)},   {"fis_ms", l->fis_ms},
            {"sent_ms", l->sent_ms},        {"from", l->from},
            {"predicted", l->predicted},    {"low", l->low},
            {"high", l->high},              {"target", l->target},
            {"far_edge_limited", l->far_edge_limited},
            {"learned_doses", l->learned_doses}, {"at", iso8601_utc(l->wall_ms)}};
  json drift = nullptr;
  if (s.ph_drift && s.tds_drift)
    drift = {{"ph_per_day", s.ph_drift->per_day},
             {"ph_sd_per_day", s.ph_drift->sd_per_day},
             {"tds_ppm_per_day", s.tds_drift->per_day},
             {"tds_sd_ppm_per_day", s.tds_drift->sd_per_day},
             {"data_days", s.ph_drift->data_days}};
  json bottles = json::object();
  for (Pump p : {Pump::ph_up, Pump::ph_down, Pump::ab_mix}) {
    const auto& b = s.bottles[index(p)];
    bottles[to_string(p)] = {{"size_ml", opt(b.size_ml)},
                             {"remaining_ml", opt(b.remaining_ml)},
                             {"days_left", opt(b.days_left)},
                             {"use_ml_per_day", b.use_ml_per_day},
                             {"low_ml", opt(b.low_ml)}};
  }
  return {{"ph", opt(s.ph)},
          {"tds_ppm", opt(s.tds_ppm)},
          {"ec_ms_cm", s.tds_ppm ? json(ec_ms_cm_from_ppm(*s.tds_ppm, s.tds_scale)) : json(nullptr)},
          {"tds_scale", conductivity::ppm_per_ms_cm(s.tds_scale)},
          {"temperature_c", opt(s.temperature_c)},
          {"volume_l", opt(s.volume_l)},
          {"readings_age_s", opt(s.readings_age_s)},
          {"pumps", pumps},
          {"locked_out", locked},
          {"cycle",
           {{"state", to_string(s.cycle_state)},
            {"next_step_in_s", opt(s.next_step_in_s)},
            {"detail", s.cycle_detail}}},
          {"paused", s.paused},
          {"band", band},
          {"today", today},
          {"sensors", sensors},
          {"alarms", alarms},
          {"alarm_active", s.alarm_active},
          {"unmatched_done", s.unmatched_done},
          {"bottles", bottles},
          {"adaptive", {{"enabled", s.adaptive}, {"response", response}, {"last_dose", last}, {"drift", drift}}}};
}

}  // namespace hydro::core
