// Home Assistant's view of a real hydrod through a real mosquitto.
//  - Every entity's device class, unit and state class against Home
//    Assistant's own tables (kSensorClasses and the others below, written
//    from homeassistant/components/{sensor,number,binary_sensor,button,
//    switch}/const.py and __init__.py: DEVICE_CLASS_UNITS,
//    DEVICE_CLASS_STATE_CLASSES), and every numeric sensor with its
//    suggested_display_precision.
//  - Every template rendered by Jinja2, the engine Home Assistant renders
//    them with (ha_render.py), against the state hydrod really publishes.
//  - The command entities driving hydrod as Home Assistant would: the
//    pause switch, the band numbers (a bound hydrod refuses is answered
//    on cmd/result and changes nothing), the crop profile select (every
//    option a command the table accepts) and the acknowledge button.
#include "hydro/app/requests.hpp"
#include "hydro/simtest/mega_sim.hpp"
#include "hydrod_process.hpp"
#include "support.hpp"

#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <fstream>
#include <map>
#include <set>

namespace hydro::telemetry::test {
namespace {

using nlohmann::json;

// Home Assistant's device classes, per component, with the units each
// allows ("" for none) and, for sensors, the state classes. Only classes
// written here pass: using a new one means copying its row from HA.
struct SensorClass {
  std::set<std::string> units;
  std::set<std::string> state_classes;
};
const std::set<std::string> kAllStateClasses = {"measurement", "total", "total_increasing"};
const std::set<std::string> kVolumeUnits = {"L", "mL", "m³", "ft³", "CCF", "MCF", "fl. oz.", "gal"};
const std::set<std::string> kDurationUnits = {"d", "h", "min", "s", "ms", "μs"};
const std::set<std::string> kTemperatureUnits = {"°C", "°F", "K"};
// HA's µS/cm is U+03BC since 2025; it reads the micro sign U+00B5 (what
// hydrod sends, and what older HA spelled it) as the same unit
// (AMBIGUOUS_UNITS).
const std::set<std::string> kConductivityUnits = {"S/cm", "mS/cm", "\u03bcS/cm", "\u00b5S/cm"};
const std::map<std::string, SensorClass> kSensorClasses = {
    {"ph", {{""}, {"measurement"}}},
    {"conductivity", {kConductivityUnits, {"measurement"}}},
    {"temperature", {kTemperatureUnits, {"measurement"}}},
    {"volume", {kVolumeUnits, {"total", "total_increasing"}}},
    {"volume_storage", {kVolumeUnits, {"measurement"}}},
    {"water", {{"L", "m³", "ft³", "CCF", "MCF", "gal"}, {"total", "total_increasing"}}},
    {"duration", {kDurationUnits, kAllStateClasses}},
    {"voltage", {{"V", "mV", "μV", "kV", "MV"}, {"measurement"}}},
    {"distance", {{"mm", "cm", "m", "km", "in", "ft", "yd", "mi"}, kAllStateClasses}},
    {"humidity", {{"%"}, {"measurement"}}},
    {"timestamp", {{""}, {}}},
    {"enum", {{""}, {}}},
};
const std::map<std::string, std::set<std::string>> kNumberClasses = {
    {"ph", {""}},
    {"conductivity", kConductivityUnits},
    {"temperature", kTemperatureUnits},
    {"volume", kVolumeUnits},
    {"volume_storage", kVolumeUnits},
    {"duration", kDurationUnits},
};
// clang-format off
const std::set<std::string> kBinarySensorClasses = {
    "battery", "battery_charging", "carbon_monoxide", "cold", "connectivity", "door",
    "garage_door", "gas", "heat", "light", "lock", "moisture", "motion", "moving",
    "occupancy", "opening", "plug", "power", "presence", "problem", "running", "safety",
    "smoke", "sound", "tamper", "update", "vibration", "window"};
// clang-format on
const std::set<std::string> kButtonClasses = {"identify", "restart", "update"};
const std::set<std::string> kSwitchClasses = {"outlet", "switch"};

std::string text(const json& j, const char* key) {
  return j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : "";
}

// The last state hydrod published that `pred` accepts (the retained one
// first, then each new one).
json state_where(Client& c, const std::function<bool(const json&)>& pred,
                 std::chrono::seconds limit = 15s) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    auto m = c.wait("hydroctl/t1/state", 1s);
    if (!m) continue;
    auto s = json::parse((*m)->to_string());
    if (pred(s)) return s;
  }
  throw std::runtime_error("no state as wanted within the limit");
}

json reply_of(Client& c, const std::string& id, std::chrono::seconds limit = 10s) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    auto m = c.wait("hydroctl/t1/cmd/result", 1s);
    if (!m) continue;
    auto r = json::parse((*m)->to_string());
    if (r["id"] == id) return r;
  }
  throw std::runtime_error("no reply with id " + id);
}

// Jinja2 renders each {template, vars}; an error is thrown with its reason.
class Renderer {
 public:
  explicit Renderer(const fs::path& dir)
      : in_(dir / "render-in.json"), out_(dir / "render-out.json") {}
  std::vector<std::string> render(const std::vector<std::pair<std::string, json>>& jobs) {
    json list = json::array();
    for (const auto& [t, vars] : jobs) list.push_back({{"template", t}, {"vars", vars}});
    write_file(in_, list.dump());
    sh(std::string("/usr/bin/python3 ") + HYDRO_TELEMETRY_TESTS + "/ha_render.py " + in_.string() +
       " " + out_.string());
    std::ifstream f(out_);
    const auto results = json::parse(f);
    std::vector<std::string> out;
    for (std::size_t i = 0; i < results.size(); ++i) {
      if (results[i].contains("error"))
        throw std::runtime_error(jobs[i].first + ": " + results[i]["error"].get<std::string>());
      out.push_back(results[i]["out"].get<std::string>());
    }
    return out;
  }
  std::string one(const std::string& t, const json& vars) { return render({{t, vars}}).at(0); }
  // A value_template as HA renders it against a state payload.
  std::string state(const json& entity, const json& state) {
    return one(entity["value_template"].get<std::string>(),
               {{"value", state.dump()}, {"value_json", state}});
  }

 private:
  fs::path in_, out_;
};

bool is_number_text(const std::string& s) {
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  return !s.empty() && end == s.c_str() + s.size() && std::isfinite(v);
}

struct HaRig {
  HaRig() {
    ha.subscribe("homeassistant/#");
    ha.subscribe("hydroctl/t1/state");
    ha.subscribe("hydroctl/t1/cmd/result");
    // hydrod publishes its state after each reading: a Mega is needed.
    fs::create_symlink(sim.pty_path(), root.path / "ttyMEGA");
    hydrod = std::make_unique<apptest::HydrodProcess>(root.path.string(),
                                                      json{{"mqtt",
                                                            {{"enabled", true},
                                                             {"url", broker.url()},
                                                             {"device_id", "t1"},
                                                             {"commands_enabled", true},
                                                             {"state_min_interval_s", 0}}}});
    const std::string last = "homeassistant/number/hydroctl_t1/dose_amount/config";
    EXPECT_TRUE(eventually(
        [&] {
          Client probe(broker.url());
          probe.subscribe(last);
          return probe.retained(300ms).contains(last);
        },
        30s))
        << hydrod->log();
    Client fresh(broker.url());
    fresh.subscribe("homeassistant/+/hydroctl_t1/+/config");
    for (const auto& [topic, payload] : fresh.retained(1000ms)) {
      if (payload.empty()) continue;  // removed (commands off, or an entity replaced)
      // homeassistant/<component>/hydroctl_t1/<object>/config
      const auto a = topic.find('/') + 1, b = topic.find('/', a);
      const auto c = topic.find('/', b + 1), d = topic.find('/', c + 1);
      entities[topic.substr(a, b - a) + "." + topic.substr(c + 1, d - c - 1)] =
          json::parse(payload);
    }
  }
  const json& entity(const std::string& id) {
    if (!entities.contains(id)) throw std::runtime_error("no entity " + id);
    return entities.at(id);
  }
  // Publishes what HA sends for `entity` with `value` (its command_template
  // rendered, or the payload as it is) and returns hydrod's reply.
  json command(const json& entity, const std::string& payload, const std::string& id) {
    ha.publish(entity["command_topic"].get<std::string>(), payload, 1, false);
    return reply_of(ha, id);
  }
  Broker broker;
  TempDir root;
  simtest::MegaSim sim{simtest::MegaSimOptions().with_speed(1).with_args(
      {"--ph", "6.0", "--tds-ppm", "1200", "--seed", "7"})};
  Client ha{broker.url()};
  std::unique_ptr<apptest::HydrodProcess> hydrod;
  std::map<std::string, json> entities;  // "sensor.ph" -> its config
  Renderer jinja{root.path};
};

TEST(HomeAssistantEntities, ClassesUnitsAndStateClassesAreHomeAssistants) {
  HaRig rig;
  ASSERT_GE(rig.entities.size(), 30u);
  const json state = state_where(rig.ha, [](const json& s) { return s.contains("band"); });
  // Every value_template against that state, in one run of Jinja2.
  std::vector<std::pair<std::string, json>> jobs;
  std::vector<std::string> ids;
  for (const auto& [id, e] : rig.entities) {
    if (!e.contains("value_template")) continue;
    jobs.emplace_back(e["value_template"].get<std::string>(),
                      json{{"value", state.dump()}, {"value_json", state}});
    ids.push_back(id);
  }
  std::map<std::string, std::string> rendered;
  const auto outs = rig.jinja.render(jobs);
  for (std::size_t i = 0; i < ids.size(); ++i) rendered[ids[i]] = outs[i];
  for (const auto& [id, e] : rig.entities) {
    SCOPED_TRACE(id + " " + e.dump());
    const std::string component = id.substr(0, id.find('.'));
    const std::string dc = text(e, "device_class"), unit = text(e, "unit_of_measurement"),
                      sc = text(e, "state_class");
    if (component == "sensor") {
      if (!dc.empty()) {
        ASSERT_TRUE(kSensorClasses.contains(dc)) << "not a sensor device class of HA's: " << dc;
        EXPECT_TRUE(kSensorClasses.at(dc).units.contains(unit)) << "unit " << unit;
        if (!sc.empty()) {
          EXPECT_TRUE(kSensorClasses.at(dc).state_classes.contains(sc)) << sc;
        }
      }
      if (!sc.empty()) {
        EXPECT_TRUE(kAllStateClasses.contains(sc)) << sc;
      }
      const bool numeric =
          !sc.empty() || !unit.empty() || (!dc.empty() && dc != "enum" && dc != "timestamp");
      // Numeric: HA shows it rounded as hydrod says, not 20.084526826743023 L.
      if (numeric) {
        ASSERT_TRUE(e.contains("suggested_display_precision"));
        EXPECT_TRUE(e["suggested_display_precision"].is_number_integer());
        EXPECT_GE(e["suggested_display_precision"].get<int>(), 0);
        EXPECT_LE(e["suggested_display_precision"].get<int>(), 3);
      }
      // The template renders against the real state: a number, or None
      // while unknown (a fresh hydrod with no Mega knows no reading).
      const auto& v = rendered[id];
      if (numeric) {
        EXPECT_TRUE(is_number_text(v) || v == "None") << v;
      }
    } else if (component == "number") {
      if (!dc.empty()) {
        ASSERT_TRUE(kNumberClasses.contains(dc)) << "not a number device class of HA's: " << dc;
        EXPECT_TRUE(kNumberClasses.at(dc).contains(unit)) << "unit " << unit;
      }
      EXPECT_TRUE(sc.empty());
      EXPECT_LT(e["min"].get<double>(), e["max"].get<double>());
      EXPECT_GE(e["step"].get<double>(), 0.001);  // HA's least step
      // A number within its range, or "None", HA's payload_reset: unknown
      // (a bottle whose size was never stated).
      if (e.contains("value_template")) {
        const auto& v = rendered[id];
        if (v != "None") {
          ASSERT_TRUE(is_number_text(v)) << v;
          EXPECT_GE(std::stod(v), e["min"].get<double>());
          EXPECT_LE(std::stod(v), e["max"].get<double>());
        }
      }
    } else if (component == "binary_sensor") {
      EXPECT_TRUE(dc.empty() || kBinarySensorClasses.contains(dc)) << dc;
      const auto& v = rendered[id];
      EXPECT_TRUE(v == "ON" || v == "OFF") << v;
    } else if (component == "button") {
      EXPECT_TRUE(dc.empty() || kButtonClasses.contains(dc)) << dc;
    } else if (component == "switch") {
      EXPECT_TRUE(dc.empty() || kSwitchClasses.contains(dc)) << dc;
      const auto& v = rendered[id];
      EXPECT_TRUE(v == e["state_on"] || v == e["state_off"]) << v;
    } else if (component == "select") {
      ASSERT_TRUE(e["options"].is_array() && !e["options"].empty());
      const std::set<json> options(e["options"].begin(), e["options"].end());
      EXPECT_EQ(options.size(), e["options"].size()) << "options repeat";
      // HA's MQTT select: at least 2 options, and a state "none" (in any
      // case) is no option at all, so no option may be called that.
      EXPECT_GE(options.size(), 2u);
      for (const auto& o : options) {
        std::string lower = o.get<std::string>();
        for (auto& ch : lower) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
        EXPECT_NE(lower, "none");
      }
      EXPECT_TRUE(options.contains(rendered[id])) << rendered[id];
    } else {
      ADD_FAILURE() << "a component the test does not know: " << component;
    }
  }
}

TEST(HomeAssistantEntities, PauseSwitchBandNumbersProfileSelectAndAckButtonDriveHydrod) {
  HaRig rig;
  // Pause: the switch's payloads are the commands, its state the paused flag.
  const auto& sw = rig.entity("switch.pause");
  EXPECT_EQ(rig.command(sw, sw["payload_on"].get<std::string>(), "ha-pause")["ok"], true);
  auto s = state_where(rig.ha, [](const json& j) { return j["paused"] == true; });
  EXPECT_EQ(rig.jinja.state(sw, s), "ON");
  EXPECT_EQ(rig.command(sw, sw["payload_off"].get<std::string>(), "ha-resume")["ok"], true);
  s = state_where(rig.ha, [](const json& j) { return j["paused"] == false; });
  EXPECT_EQ(rig.jinja.state(sw, s), "OFF");
  EXPECT_EQ(rig.hydrod->status()["paused"], false);

  // The band: each number sends set_band with its bound.
  auto set = [&](const std::string& object, double value) {
    const auto& n = rig.entity("number.band_" + object);
    return rig.command(n,
                       rig.jinja.one(n["command_template"].get<std::string>(), {{"value", value}}),
                       "ha-band-" + object);
  };
  EXPECT_EQ(set("ph_min", 5.6)["ok"], true);
  EXPECT_EQ(set("tds_max_ppm", 1300)["ok"], true);
  s = state_where(rig.ha, [](const json& j) {
    return j["band"]["ph_min"] == 5.6 && j["band"]["tds_max_ppm"] == 1300;
  });
  EXPECT_EQ(rig.jinja.state(rig.entity("number.band_ph_min"), s), "5.6");
  EXPECT_EQ(rig.jinja.state(rig.entity("number.band_tds_max_ppm"), s), "1300.0");
  // Within the number's range, but above the band's top: hydrod refuses,
  // says why, and the band stays.
  const double ph_max = s["band"]["ph_max"].get<double>();
  const auto refused = set("ph_min", ph_max + 0.5);
  EXPECT_EQ(refused["ok"], false) << refused.dump();
  EXPECT_NE(refused["error"]["message"].get<std::string>().find("pH band must lie within"),
            std::string::npos)
      << refused.dump();
  EXPECT_EQ(rig.hydrod->status()["band"]["ph_min"], 5.6);

  // The crop profile: every option renders to a command the table takes
  // from afar; choosing one sets it, "no profile" clears it.
  const auto& sel = rig.entity("select.crop_profile");
  const auto tmpl = sel["command_template"].get<std::string>();
  std::vector<std::pair<std::string, json>> jobs;
  for (const auto& o : sel["options"]) jobs.emplace_back(tmpl, json{{"value", o}});
  const auto commands = rig.jinja.render(jobs);
  for (const auto& c : commands) {
    const auto parsed = app::parse_request(json::parse(c), 0, app::Origin{true, 60000, 100});
    EXPECT_TRUE(parsed.command) << c << ": " << parsed.error_message;
  }
  EXPECT_FALSE(rig.entities.contains("sensor.crop_profile"));  // the select shows it
  EXPECT_EQ(
      rig.command(sel, rig.jinja.one(tmpl, {{"value", "tomato/flowering"}}), "ha-profile")["ok"],
      true);
  s = state_where(rig.ha, [](const json& j) { return j["profile"]["profile"] == "tomato"; });
  EXPECT_EQ(rig.jinja.state(sel, s), "tomato/flowering");
  EXPECT_EQ(rig.command(sel, rig.jinja.one(tmpl, {{"value", "no profile"}}), "ha-profile")["ok"],
            true);
  s = state_where(rig.ha, [](const json& j) { return j["profile"]["profile"].is_null(); });
  EXPECT_EQ(rig.jinja.state(sel, s), "no profile");

  // Acknowledge: every open alarm not yet acknowledged (the pH probe
  // pulled out in mega-sim: sensor_ph).
  rig.sim.control({{"cmd", "fault"}, {"ph_probe", "disconnected"}});
  s = state_where(rig.ha, [](const json& j) {
    for (const auto& a : j["alarms"])
      if (a["code"] == "sensor_ph" && a["acked"] == false) return true;
    return false;
  });
  std::string ack_id;
  for (const auto& a : s["alarms"])
    if (a["code"] == "sensor_ph") ack_id = "ha-ack-" + a["id"].dump();
  const auto& btn = rig.entity("button.ack_alarms");
  EXPECT_EQ(rig.command(btn, btn["payload_press"].get<std::string>(), ack_id)["ok"], true);
  s = state_where(rig.ha, [](const json& j) {
    for (const auto& a : j["alarms"])
      if (a["code"] == "sensor_ph") return a["acked"] == true;
    return false;
  });
  // Nothing left to acknowledge: one reply says so.
  EXPECT_EQ(rig.command(btn, btn["payload_press"].get<std::string>(), "ha-ack")["result"]["acked"],
            json::array());
  EXPECT_EQ(rig.hydrod->stop(), 0);
}

}  // namespace
}  // namespace hydro::telemetry::test
