#include "hydro/telemetry/payloads.hpp"

#include "hydro/common/crops.hpp"
#include "hydro/common/json_text.hpp"
#include "hydro/common/limits.hpp"
#include "hydro/common/operator_commands.hpp"

#include <array>
#include <charconv>
#include <cmath>
#include <regex>

namespace hydro::telemetry {

using nlohmann::json;

Topics::Topics(const MqttConfig& c)
    : base(c.base_topic()),
      state(base + "/state"),
      event(base + "/event"),
      availability(base + "/availability"),
      cmd(base + "/cmd"),
      cmd_result(base + "/cmd/result"),
      ha_dose_prefix(base + "/cmd/ha_dose/"),
      ha_dose_amount_cmd(base + "/cmd/ha_dose_amount"),
      ha_dose_amount_state(base + "/ha_dose_amount"),
      ha_ack(base + "/cmd/ha_ack"),
      ha_status(c.homeassistant.discovery_prefix + "/status") {}

namespace {

struct PumpName {
  const char* id;
  const char* label;
};
constexpr std::array<PumpName, 3> kDosingPumps{
    {{"ph_up", "pH Up"}, {"ph_down", "pH Down"}, {"ab_mix", "AB mix"}}};

struct Sensor {
  std::string object, name, value_template;
  json extra;  // device_class, unit_of_measurement, state_class, icon, ...
};

// "lettuce/seedling", or `none_text` without a profile: the crop profile in
// force, as the select's options name it.
std::string profile_template(const std::string& none_text) {
  return "{{ value_json.profile.profile ~ '/' ~ value_json.profile.stage if "
         "value_json.profile.profile else '" +
         none_text + "' }}";
}
// The select's option for no profile. Not "none": HA's MQTT select reads a
// state "none" (in any case) as no option chosen at all.
constexpr const char* kNoProfile = "no profile";

std::vector<Sensor> sensors() {
  std::vector<Sensor> s = {
      {"ph", "pH", "{{ value_json.ph }}",
       {{"device_class", "ph"}, {"state_class", "measurement"},
        {"suggested_display_precision", 2}}},
      // HA has no device class for dissolved solids: a plain ppm measurement.
      {"tds", "TDS", "{{ value_json.tds_ppm }}",
       {{"unit_of_measurement", "ppm"}, {"state_class", "measurement"},
        {"suggested_display_precision", 0}, {"icon", "mdi:water-opacity"}}},
      // The same channel as EC (ppm / sensors.tds.ec_scale), in HA's
      // conductivity device class, which is in µS/cm.
      {"ec", "EC", "{{ (value_json.ec_ms_cm * 1000) | round(0) if value_json.ec_ms_cm is number else none }}",
       {{"device_class", "conductivity"}, {"unit_of_measurement", "µS/cm"},
        {"state_class", "measurement"}, {"suggested_display_precision", 0}}},
      {"temperature", "Water temperature", "{{ value_json.temperature_c }}",
       {{"device_class", "temperature"}, {"unit_of_measurement", "°C"},
        {"state_class", "measurement"}, {"suggested_display_precision", 1}}},
      {"volume", "Reservoir volume", "{{ value_json.volume_l }}",
       {{"device_class", "volume_storage"}, {"unit_of_measurement", "L"},
        {"state_class", "measurement"}, {"suggested_display_precision", 1}}},
      {"cycle_state", "Cycle state", "{{ value_json.cycle.state }}",
       {{"icon", "mdi:state-machine"}}},
      // Grower features: the pH probe's health (the crop profile is a
      // select, or a sensor without commands: below).
      {"ph_probe_slope", "pH probe slope", "{{ value_json.probe_health.ph.slope_pct }}",
       {{"unit_of_measurement", "%"}, {"entity_category", "diagnostic"},
        {"suggested_display_precision", 1}, {"icon", "mdi:test-tube"}}},
  };
  // The drift between doses (docs/control.md, "Drift"); none without
  // adaptive dosing.
  s.push_back({"ph_drift", "pH drift",
               "{{ value_json.adaptive.drift.ph_per_day if value_json.adaptive.drift else none }}",
               {{"unit_of_measurement", "pH/d"}, {"state_class", "measurement"},
                {"suggested_display_precision", 2}, {"icon", "mdi:trending-up"}}});
  s.push_back({"tds_drift", "TDS drift",
               "{{ value_json.adaptive.drift.tds_ppm_per_day if value_json.adaptive.drift else none }}",
               {{"unit_of_measurement", "ppm/d"}, {"state_class", "measurement"},
                {"suggested_display_precision", 0}, {"icon", "mdi:trending-up"}}});
  for (const auto& p : kDosingPumps) {
    const std::string id = p.id;
    s.push_back({"today_" + id + "_ms", std::string(p.label) + " dosed today (time)",
                 "{{ value_json.today." + id + ".ms }}",
                 {{"device_class", "duration"}, {"unit_of_measurement", "ms"},
                  {"state_class", "total_increasing"}, {"suggested_display_precision", 0}}});
    s.push_back({"today_" + id + "_ml", std::string(p.label) + " dosed today",
                 "{{ value_json.today." + id + ".ml }}",
                 {{"device_class", "volume"}, {"unit_of_measurement", "mL"},
                  {"state_class", "total_increasing"}, {"suggested_display_precision", 1}}});
    // The bottle (docs/control.md, "Know the bottles"): none until its size is set.
    const std::string bottle = "value_json.bottles." + id;
    s.push_back({"bottle_" + id + "_remaining_ml", std::string(p.label) + " bottle left",
                 "{{ " + bottle + ".remaining_ml }}",
                 {{"device_class", "volume_storage"}, {"unit_of_measurement", "mL"},
                  {"state_class", "measurement"}, {"suggested_display_precision", 0}}});
    s.push_back({"bottle_" + id + "_days_left", std::string(p.label) + " bottle days left",
                 "{{ " + bottle + ".days_left }}",
                 {{"unit_of_measurement", "d"}, {"state_class", "measurement"},
                  {"suggested_display_precision", 1}, {"icon", "mdi:calendar-clock"}}});
    s.push_back({"bottle_" + id + "_use_ml_per_day", std::string(p.label) + " use per day",
                 "{{ " + bottle + ".use_ml_per_day }}",
                 {{"unit_of_measurement", "mL/d"}, {"state_class", "measurement"},
                  {"suggested_display_precision", 1}, {"icon", "mdi:chart-line"}}});
  }
  return s;
}

}  // namespace

std::vector<Publication> ha_discovery(const MqttConfig& c, std::string_view sw_version,
                                      std::string_view support_url) {
  const Topics t(c);
  const std::string node = "hydroctl_" + c.device_id;
  const json device = {{"identifiers", json::array({node})},
                       {"name", c.homeassistant.device_name},
                       {"model", "hydroctl NFT controller"},
                       {"manufacturer", "hydroctl"},
                       {"sw_version", sw_version}};
  // Home Assistant logs which software published an entity from this block.
  json origin = {{"name", "hydroctl"}, {"sw_version", sw_version}};
  if (!support_url.empty()) origin["support_url"] = support_url;
  std::vector<Publication> out;
  auto add = [&](const std::string& component, const std::string& object, const std::string& name,
                 json fields, bool wanted = true) {
    const std::string topic =
        c.homeassistant.discovery_prefix + "/" + component + "/" + node + "/" + object + "/config";
    if (!wanted) {
      out.push_back({topic, ""});
      return;
    }
    fields["name"] = name;
    fields["unique_id"] = node + "_" + object;
    // HA 2025.10 replaced object_id with default_entity_id (<component>.<id>)
    // and ignores object_id from 2026.4; older HA knows only object_id, so both.
    fields["object_id"] = node + "_" + object;
    fields["default_entity_id"] = component + "." + node + "_" + object;
    fields["availability_topic"] = t.availability;
    fields["payload_available"] = "online";
    fields["payload_not_available"] = "offline";
    fields["device"] = device;
    fields["o"] = origin;
    fields["qos"] = 1;
    out.push_back({topic, json_text::dump(fields)});
  };

  for (auto& s : sensors()) {
    json f = s.extra;
    f["state_topic"] = t.state;
    f["value_template"] = s.value_template;
    add("sensor", s.object, s.name, std::move(f));
  }
  add("binary_sensor", "alarm_active", "Alarm",
      {{"state_topic", t.state}, {"device_class", "problem"},
       {"value_template", "{{ 'ON' if value_json.alarm_active else 'OFF' }}"}});
  // On while probe_worn, calibration_due or probe_suspect is open.
  add("binary_sensor", "ph_probe", "pH probe",
      {{"state_topic", t.state}, {"device_class", "problem"}, {"entity_category", "diagnostic"},
       {"value_template",
        "{{ 'ON' if value_json.alarms | selectattr('code', 'in', "
        "['probe_worn', 'calibration_due', 'probe_suspect']) | list | count > 0 else 'OFF' }}"}});
  add("binary_sensor", "link_up", "Mega link",
      {{"state_topic", t.state}, {"device_class", "connectivity"}, {"entity_category", "diagnostic"},
       {"value_template", "{{ 'ON' if value_json.link.up else 'OFF' }}"}});

  const bool cmds = c.commands_enabled;
  // Paused or not, from the state (a pause from the socket or Blynk shows
  // too); switching runs the pause and resume commands.
  add("switch", "pause", "Pause dosing",
      {{"command_topic", t.cmd},
       {"payload_on", json_text::dump({{"id", "ha-pause"}, {"cmd", "pause"}})},
       {"payload_off", json_text::dump({{"id", "ha-resume"}, {"cmd", "resume"}})},
       {"state_topic", t.state},
       {"value_template", "{{ 'ON' if value_json.paused else 'OFF' }}"},
       {"state_on", "ON"},
       {"state_off", "OFF"},
       {"icon", "mdi:pause"}},
      cmds);
  // Acknowledges every open alarm not yet acknowledged: a button carries no
  // alarm id, so its press goes to its own topic and Telemetry sends one
  // `ack` per alarm of the last state (validated like any command).
  add("button", "ack_alarms", "Acknowledge alarms",
      {{"command_topic", t.ha_ack}, {"payload_press", "PRESS"}, {"icon", "mdi:bell-check"}}, cmds);
  // The band as numbers: each sends `set_band` with its one bound, in the
  // command table's range; hydrod checks it against the other bound (min
  // below max, the least width) and refuses with the reason on cmd/result.
  const auto& set_band = *ops::find("set_band");
  struct BandBound {
    const char* field;
    const char* name;
  };
  for (const auto b :
       {BandBound{"ph_min", "pH band low"}, BandBound{"ph_max", "pH band high"},
        BandBound{"tds_min_ppm", "TDS band low"}, BandBound{"tds_max_ppm", "TDS band high"}}) {
    const auto& f = *ops::find_field(set_band, b.field);
    const bool ph = f.unit == "pH";
    const std::string field = b.field;
    json n = {{"command_topic", t.cmd},
              {"command_template", R"({"id":"ha-band-)" + field + R"(","cmd":"set_band",")" +
                                       field + R"(":{{ value }}})"},
              {"state_topic", t.state},
              {"value_template", "{{ value_json.band." + field + " }}"},
              {"min", f.min},
              {"max", f.max},
              {"step", ph ? 0.01 : 1.0},
              {"mode", "box"},
              {"entity_category", "config"}};
    if (ph)
      n["device_class"] = "ph";
    else
      n["unit_of_measurement"] = std::string(f.unit);
    add("number", "band_" + field, b.name, std::move(n), cmds);
  }
  // The crop profile: "crop/stage" of every row of the built-in table, or
  // "no profile" (back to the config's schedule or band). Without commands
  // a read-only sensor shows it instead (as before, "none" without one).
  json options = json::array({kNoProfile});
  for (const auto& st : crops::kStages)
    options.push_back(std::string(st.crop) + "/" + std::string(st.stage));
  const std::string profile_command =
      "{% if value == '" + std::string(kNoProfile) + "' %}" +
      R"({"id":"ha-profile","cmd":"profile","action":"clear"})" +
      "{% else %}{% set p = value.split('/') %}" +
      R"({"id":"ha-profile","cmd":"profile","action":"set","name":"{{ p[0] }}","stage":"{{ p[1] }}"})" +
      "{% endif %}";
  add("select", "crop_profile", "Crop profile",
      {{"command_topic", t.cmd},
       {"command_template", profile_command},
       {"state_topic", t.state},
       {"value_template", profile_template(kNoProfile)},
       {"options", options},
       {"icon", "mdi:sprout"}},
      cmds);
  add("sensor", "crop_profile", "Crop profile",
      {{"state_topic", t.state},
       {"value_template", profile_template("none")},
       {"icon", "mdi:sprout"}},
      !cmds);
  // A button cannot carry the number entity's value, so its press goes to a
  // per-pump topic and Telemetry builds the full dose command from the amount
  // last set on the number entity (then validates it like any command).
  for (const auto& p : kDosingPumps) {
    add("button", std::string("dose_") + p.id, std::string("Dose ") + p.label,
        {{"command_topic", t.ha_dose_prefix + p.id}, {"payload_press", "PRESS"},
         {"icon", "mdi:water-plus"}},
        cmds);
  }
  // A refill button per bottle, and its size as a number: setting it is
  // `bottle set` (the bottle is full at that size).
  for (const auto& p : kDosingPumps) {
    const std::string id = p.id;
    add("button", "bottle_" + id + "_refill", std::string("Refill ") + p.label + " bottle",
        {{"command_topic", t.cmd},
         {"payload_press", json_text::dump({{"id", "ha-bottle-refill-" + id},
                                            {"cmd", "bottle"},
                                            {"action", "refill"},
                                            {"pump", id}})},
         {"icon", "mdi:bottle-tonic-plus"}},
        cmds);
    add("number", "bottle_" + id + "_size_ml", std::string(p.label) + " bottle size",
        {{"command_topic", t.cmd},
         {"command_template", R"({"id":"ha-bottle-set-)" + id +
                                  R"(","cmd":"bottle","action":"set","pump":")" + id +
                                  R"(","ml":{{ value }}})"},
         {"state_topic", t.state},
         {"value_template", "{{ value_json.bottles." + id + ".size_ml }}"},
         {"min", 1},
         {"max", limits::kMaxBottleMl},
         {"step", 1},
         {"mode", "box"},
         {"unit_of_measurement", "mL"},
         {"entity_category", "config"}},
        cmds);
  }
  const bool ms = c.homeassistant.dose_unit == "ms";
  add("number", "dose_amount", ms ? "Manual dose time" : "Manual dose volume",
      {{"command_topic", t.ha_dose_amount_cmd},
       {"state_topic", t.ha_dose_amount_state},
       {"min", ms ? 1.0 : 0.01},
       {"max", ms ? static_cast<double>(c.max_dose_ms) : c.max_dose_ml},
       {"step", ms ? 1.0 : 0.01},
       {"mode", "box"},
       {"unit_of_measurement", ms ? "ms" : "mL"},
       {"entity_category", "config"}},
      cmds);
  return out;
}

namespace {

bool moved(const json& a, const json& b, const char* key, double threshold) {
  const json* x = a.contains(key) ? &a[key] : nullptr;
  const json* y = b.contains(key) ? &b[key] : nullptr;
  if (x == nullptr || y == nullptr) return x != y;
  if (x->is_number() && y->is_number())
    return std::fabs(x->get<double>() - y->get<double>()) > threshold;
  return *x != *y;  // null <-> value is a change
}

json discrete(const json& s) {
  json d = json::object();
  // The band and the profile too: Home Assistant's band numbers and profile
  // select show what was just set, not the value of the last interval.
  for (const char* k : {"cycle", "paused", "alarms", "alarm_active", "band", "profile"})
    if (s.contains(k)) d[k] = s[k];
  if (auto it = s.find("pumps"); it != s.end() && it->is_object())
    for (const auto& [name, p] : it->items())
      if (p.is_object() && p.contains("on")) d["pumps"][name] = p["on"];
  if (auto it = s.find("link"); it != s.end() && it->is_object() && it->contains("up"))
    d["link_up"] = (*it)["up"];
  if (d.contains("cycle") && d["cycle"].is_object()) d["cycle"].erase("next_step_in_s");
  return d;
}

}  // namespace

bool significant_change(const json& prev, const json& next) {
  if (!prev.is_object() || !next.is_object()) return prev != next;
  return moved(prev, next, "ph", 0.05) || moved(prev, next, "tds_ppm", 10) ||
         moved(prev, next, "temperature_c", 0.5) || moved(prev, next, "volume_l", 0.5) ||
         discrete(prev) != discrete(next);
}

json blynk_batch(const json& state, const std::map<std::string, BlynkDatastream>& datastreams) {
  json batch = json::object();
  for (const auto& [name, ds] : datastreams) {
    const json::json_pointer ptr(ds.pointer);
    if (!state.contains(ptr)) continue;
    const json& v = state[ptr];
    if (ds.type == BlynkDatastream::Type::boolean) {
      // A Boolean datastream takes only true/false; 0/1 from a counter-like
      // field is read as one, anything else is left out (Blynk would refuse it).
      if (v.is_boolean()) batch[name] = v;
      else if (v.is_number() && (v == 0 || v == 1)) batch[name] = v == 1;
    } else if (v.is_boolean()) {
      batch[name] = v.get<bool>() ? 1 : 0;
    } else if (v.is_number() || v.is_string()) {
      batch[name] = v;
    }
  }
  return batch;
}

DownlinkCommand blynk_downlink_command(const BlynkControl& control, std::string_view datastream,
                                       std::string_view payload) {
  double value = 0;
  const auto* end = payload.data() + payload.size();
  auto [ptr, ec] = std::from_chars(payload.data(), end, value);
  if (payload.empty() || ec != std::errc() || ptr != end || !std::isfinite(value))
    return {std::nullopt, "datastream " + std::string(datastream) + ": value \"" +
                              json_text::printable(payload, 32) + "\" is not a number"};
  // Integers stay integers so the validator can tell 500 from 500.5.
  const json number = std::floor(value) == value && std::fabs(value) < 9e15
                          ? json(static_cast<std::int64_t>(value))
                          : json(value);
  const std::string id = "blynk-" + std::string(datastream);
  switch (control.kind) {
    case BlynkControl::Kind::pause:
      if (value != 0 && value != 1)
        return {std::nullopt, "datastream " + std::string(datastream) +
                                  ": a pause switch must be 0 or 1"};
      return {json{{"id", id}, {"cmd", value == 1 ? "pause" : "resume"}}, {}};
    case BlynkControl::Kind::dose_ms:
      return {json{{"id", id}, {"cmd", "dose"}, {"pump", control.pump}, {"ms", number}}, {}};
    case BlynkControl::Kind::dose_ml:
      return {json{{"id", id}, {"cmd", "dose"}, {"pump", control.pump}, {"ml", number}}, {}};
    case BlynkControl::Kind::ack:
      return {json{{"id", id}, {"cmd", "ack"}, {"alarm_id", number}}, {}};
  }
  return {std::nullopt, "unreachable"};
}

std::optional<std::string> parse_redirect(std::string_view payload, bool current_tls,
                                          int default_port) {
  static const std::regex re(R"(^(?:(tcp|mqtt|ssl|mqtts)://)?([A-Za-z0-9.\-]+)(?::([0-9]{1,5}))?/?$)");
  std::cmatch m;
  if (payload.size() > kMaxBrokerUrlLength ||
      !std::regex_match(payload.begin(), payload.end(), m, re))
    return std::nullopt;
  bool tls = current_tls;
  if (m[1].matched) tls = m[1] == "ssl" || m[1] == "mqtts";
  const int port = m[3].matched ? std::stoi(m[3].str()) : default_port;
  if (port <= 0 || port > 65535) return std::nullopt;
  return std::string(tls ? "ssl" : "tcp") + "://" + m[2].str() + ":" + std::to_string(port);
}

}  // namespace hydro::telemetry
