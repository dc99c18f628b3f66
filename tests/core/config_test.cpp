#include "hydro/core/config.hpp"

#include <gtest/gtest.h>

namespace hydro::core {
namespace {

using hydro::config::Issues;
using hydro::config::ObjectReader;

struct Parsed {
  ControllerConfig config;
  Issues issues;
};

Parsed parse(const std::string& text) {
  Parsed p;
  const auto j = hydro::config::parse_json_text(text, "test.json");
  ObjectReader root(&j, "", p.issues);
  p.config = parse_controller_config(root, p.issues);
  return p;
}

TEST(Config, EmptyFileGivesThePapersDefaults) {
  auto p = parse("{}");
  ASSERT_TRUE(p.issues.ok()) << p.issues.str();
  const auto& c = p.config;
  EXPECT_DOUBLE_EQ(c.control.band.ph_min, 5.5);
  EXPECT_DOUBLE_EQ(c.control.band.ph_max, 6.5);
  EXPECT_DOUBLE_EQ(c.control.band.tds_min_ppm, 1050);
  EXPECT_DOUBLE_EQ(c.control.band.tds_max_ppm, 1400);
  EXPECT_DOUBLE_EQ(c.control.mix_s, 60);
  EXPECT_DOUBLE_EQ(c.level.target_l, 20);
  EXPECT_DOUBLE_EQ(c.level.low_l, 19);
  EXPECT_DOUBLE_EQ(c.sensors.ph.slope_ph_per_v, 3.5);
  EXPECT_DOUBLE_EQ(c.sensors.volume_limits.max, 27.5);
  for (Pump pump : kPumps)
    EXPECT_LE(c.dosing.pumps[index(pump)].max_dose_ms, firmware_max_ms(pump));
}

// The pumps and their firmware maxima are those of the serial protocol's
// channel table (commands.def), which the firmware compiles and reports in
// HELLO: a cap up to the table's maximum is accepted, one ms more is refused
// naming the table's number.
TEST(Config, PumpCapsAreTheChannelMaximaOfCommandsDef) {
  struct Channel {
    int index;
    std::string name;
    int max_ms;
  };
  const std::vector<Channel> table = {
#define HYDRO_CHANNEL(index, name, max_ms, dosing) {index, #name, static_cast<int>(max_ms)},
#include "hydro/protocol/commands.def"
  };
  ASSERT_EQ(table.size(), kPumps.size());
  for (const auto& ch : table) {
    SCOPED_TRACE(ch.name);
    const auto pump = pump_from_string(ch.name);
    ASSERT_TRUE(pump);
    EXPECT_EQ(static_cast<int>(index(*pump)), ch.index);
    EXPECT_EQ(to_string(*pump), ch.name);
    EXPECT_EQ(firmware_max_ms(*pump), ch.max_ms);
    auto with = [&](const char* key, int ms) {
      return parse(R"({"dosing": {"pumps": {")" + ch.name + R"(": {")" + key + R"(": )" +
                   std::to_string(ms) + ", \"max_day_ms\": 86400000}}}}");
    };
    const auto at_max = with("max_dose_ms", ch.max_ms);
    EXPECT_TRUE(at_max.issues.ok()) << at_max.issues.str();
    EXPECT_EQ(at_max.config.dosing.pumps[index(*pump)].max_dose_ms, ch.max_ms);
    const std::string path = "dosing.pumps." + ch.name;
    for (const char* key : {"max_dose_ms", "min_pulse_ms"}) {
      const auto above = with(key, ch.max_ms + 1);
      ASSERT_FALSE(above.issues.ok()) << key;
      EXPECT_NE(above.issues.str().find(path + "." + key), std::string::npos) << above.issues.str();
      EXPECT_NE(above.issues.str().find(std::to_string(ch.max_ms)), std::string::npos) << above.issues.str();
    }
  }
}

TEST(Config, FullSectionIsRead) {
  auto p = parse(R"({
    "sensors": {"vref_v": 5.0, "window": 7,
                "ph": {"calibration": [{"volts": 1.5, "ph": 4.0}, {"volts": 2.0, "ph": 7.0},
                                       {"volts": 2.6, "ph": 10.0}], "spike_ph": 0.8},
                "tds": {"k": 1.1}, "temperature": {"sensor": "fixed", "fixed_c": 22},
                "sonar": {"sound_speed": "temperature"}},
    "control": {"ph_min": 5.8, "ph_max": 6.2, "mix_s": 20},
    "dosing": {"pumps": {"ph_up": {"ml_per_s": 2.0, "max_dose_ml": 3.0, "max_day_ml": 20}},
               "reversal_margin_ph": 0.5},
    "level": {"reservoir": {"shape": "cylindrical", "diameter_cm": 40, "sensor_height_cm": 40,
                            "capacity_l": 40}, "low_l": 28, "target_l": 30, "high_l": 35}
  })");
  ASSERT_TRUE(p.issues.ok()) << p.issues.str();
  const auto& c = p.config;
  EXPECT_EQ(c.sensors.filter.window, 7);
  EXPECT_EQ(c.sensors.ph.points.size(), 3u);
  EXPECT_EQ(c.sensors.temperature_sensor, TemperatureSensor::fixed);
  EXPECT_EQ(c.sensors.sound_speed, SoundSpeed::temperature);
  EXPECT_DOUBLE_EQ(c.control.mix_s, 20);
  // mL caps convert through the pump's calibration and win when stricter.
  EXPECT_EQ(c.dosing.pumps[index(Pump::ph_up)].max_dose_ms, 1500);
  EXPECT_EQ(c.dosing.pumps[index(Pump::ph_up)].max_day_ms, 10000);
  EXPECT_EQ(c.level.reservoir.shape, ReservoirShape::cylindrical);
  EXPECT_DOUBLE_EQ(c.sensors.volume_limits.max, 44.0);
}

TEST(Config, ErrorsNameThePath) {
  struct Case { const char* text; const char* path; const char* words; };
  const Case cases[] = {
      {R"({"dosing": {"pumps": {"ph_up": {"max_dose_ms": 4000}}}})", "dosing.pumps.ph_up.max_dose_ms",
       "firmware's maximum"},
      {R"({"dosing": {"pumps": {"water": {"max_dose_ms": 130000}}}})",
       "dosing.pumps.water.max_dose_ms", "120000"},
      {R"({"dosing": {"pumps": {"ph_pump": {}}}})", "dosing.pumps.ph_pump", "unknown key"},
      {R"({"level": {"low_l": 21}})", "level.low_l", "below target_l"},
      {R"({"level": {"high_l": 26}})", "level.high_l", "capacity_l"},
      {R"({"level": {"reservoir": {"capacity_l": 50}}})", "level.reservoir.capacity_l", "holds"},
      {R"({"level": {"reservoir": {"shape": "table", "table": [{"distance_cm": 5, "volume_l": 20},
                                                                {"distance_cm": 4, "volume_l": 10}]}}})",
       "level.reservoir.table[1]", "increase"},
      {R"({"level": {"reservoir": {"shape": "table"}}})", "level.reservoir.table", "required"},
      {R"({"level": {"reservoir": {"length_cm": 30}}})", "level.reservoir.length_cm", "rectangular"},
      {R"({"level": {"reservoir": {"shape": "rectangular", "diameter_cm": 30}}})",
       "level.reservoir.diameter_cm", "cylindrical"},
      {R"({"control": {"ph_min": 6.5, "ph_max": 6.0}})", "control.ph_min", "pH band"},
      {R"({"control": {"mix_s": 0}})", "control.mix_s", "within"},
      {R"({"control": {"far_edge_risk": 0.9}})", "control.far_edge_risk", "within"},
      {R"({"sensors": {"ph": {"calibration": [{"volts": 2.0, "ph": 7.0}]}}})",
       "sensors.ph.calibration", "2 or 3 points"},
      {R"({"sensors": {"ph": {"calibration": [{"volts": 2.0, "ph": 7.0}, {"volts": 1.5, "ph": 4.0}]}}})",
       "sensors.ph.calibration[1]", "volts must increase"},
      {R"({"sensors": {"ph": {"calibration": [{"volts": 2.0, "ph": 7.0}, {"volts": 2.0, "ph": 4.0}]}}})",
       "sensors.ph.calibration[1]", "volts must increase"},  // identical volts: a division by zero
      // A flat segment reads one pH for a whole range of volts; a bend back
      // maps two pH values to one reading. Both would dose blind.
      {R"({"sensors": {"ph": {"calibration": [{"volts": 1.5, "ph": 4.0}, {"volts": 2.0, "ph": 4.0},
                                              {"volts": 2.5, "ph": 10.0}]}}})",
       "sensors.ph.calibration[1]", "ph must change"},
      {R"({"sensors": {"ph": {"calibration": [{"volts": 1.5, "ph": 4.0}, {"volts": 2.0, "ph": 7.0},
                                              {"volts": 2.5, "ph": 5.0}]}}})",
       "sensors.ph.calibration[2]", "same direction"},
      {R"({"sensors": {"ph": {"slope_ph_per_v": 0}}})", "sensors.ph.slope_ph_per_v", "0"},
      {R"({"sensors": {"ph": {"min_ph": 8, "max_ph": 7}}})", "sensors.ph.max_ph", "greater"},
      {R"({"sensors": {"temperature": {"sensor": "ds18b20"}}})", "sensors.temperature.sensor", "one of"},
      {R"({"sensors": {"tds": {"kk": 1}}})", "sensors.tds.kk", "unknown key"},
      {R"({"level": {"max_fill_s": 900}})", "level.max_fill_s", "max_fill_per_hour_s"},
      {R"({"dosing": {"pumps": {"ab_mix": {"min_pulse_ms": 6000}}}})", "dosing.pumps.ab_mix.min_pulse_ms",
       "per-dose cap"},
      // A stated bottle: its strength in the pump's own unit, a spread above 1.
      {R"({"dosing": {"pumps": {"ph_up": {"bottle": {"mg_per_l": 1}}}}})",
       "dosing.pumps.ph_up.bottle.mg_per_l", "unknown key"},
      {R"({"dosing": {"pumps": {"ph_down": {"bottle": {}}}}})", "dosing.pumps.ph_down.bottle.mol_per_l",
       "required"},
      {R"({"dosing": {"pumps": {"ab_mix": {"bottle": {"mg_per_l": 86800, "spread": 1}}}}})",
       "dosing.pumps.ab_mix.bottle.spread", "within"},
      {R"({"dosing": {"pumps": {"water": {"bottle": {"mol_per_l": 1}}}}})", "dosing.pumps.water.bottle",
       "no bottle"},
  };
  for (const auto& c : cases) {
    auto p = parse(c.text);
    bool found = false;
    for (const auto& e : p.issues.errors())
      found |= e.path == c.path && e.message.find(c.words) != std::string::npos;
    EXPECT_TRUE(found) << c.text << "\n got: " << p.issues.str();
  }
}

// A loose mL cap on a slow pump is 1e11 ms: it must lose to the ms cap, not
// overflow an int into a negative cap.
TEST(Config, HugeMlCapsDoNotOverflow) {
  auto p = parse(R"({"dosing": {"pumps": {"ph_up": {"ml_per_s": 0.01, "max_dose_ml": 1000000,
                                                   "max_day_ml": 1000000000}}}})");
  EXPECT_TRUE(p.issues.ok()) << p.issues.str();
  EXPECT_EQ(p.config.dosing.pumps[0].max_dose_ms, 2000);
  EXPECT_EQ(p.config.dosing.pumps[0].max_day_ms, 20000);
}

TEST(Config, BottlesAreUnknownUnlessStated) {
  const auto none = parse("{}");
  for (const auto& b : none.config.dosing.bottles) EXPECT_FALSE(b);
  const auto p = parse(R"({"dosing": {"pumps": {"ph_up": {"bottle": {"mol_per_l": 1.1}},
                                               "ab_mix": {"bottle": {"mg_per_l": 90000, "spread": 1.5}}}}})");
  ASSERT_TRUE(p.issues.ok()) << p.issues.str();
  const auto& up = p.config.dosing.bottles[index(Pump::ph_up)];
  const auto& ab = p.config.dosing.bottles[index(Pump::ab_mix)];
  ASSERT_TRUE(up && ab);
  EXPECT_DOUBLE_EQ(up->mol_per_l, 1.1);
  EXPECT_DOUBLE_EQ(up->spread, 1.2);
  EXPECT_DOUBLE_EQ(ab->mg_per_l, 90000);
  EXPECT_DOUBLE_EQ(ab->spread, 1.5);
  EXPECT_FALSE(p.config.dosing.bottles[index(Pump::ph_down)]);
}

TEST(Config, BandValidation) {
  EXPECT_FALSE(validate_band(Band{}));
  EXPECT_TRUE(validate_band(Band{6.0, 6.1, 1050, 1400}));
  EXPECT_TRUE(validate_band(Band{5.5, 6.5, 1400, 1050}));
  EXPECT_TRUE(validate_band(Band{-1, 6.5, 1050, 1400}));
}

}  // namespace
}  // namespace hydro::core

namespace hydro::core {
namespace {

// Issue 20, item 10: both EC and ppm for a bound also gave "unknown key"
// for the one not read, and ec_max_ms_cm 10.01 (above 10) also gave "band
// 1050..0" from the 0 it fell back to. One error each, naming the key.
TEST(Config, ABadTdsBoundGivesOneError) {
  struct Case {
    const char* text;
    const char* path;
    const char* words;
  };
  const Case cases[] = {
      {R"({"control": {"tds_max_ppm": 1400, "ec_max_ms_cm": 2.8}})", "control.ec_max_ms_cm",
       "not both"},
      {R"({"control": {"tds_min_ppm": 1000, "ec_min_ms_cm": 2.0}})", "control.ec_min_ms_cm",
       "not both"},
      {R"({"control": {"ec_max_ms_cm": 10.01}})", "control.ec_max_ms_cm", "within"},
      {R"({"control": {"ph_max": 14.5}})", "control.ph_max", "within"},
  };
  for (const auto& c : cases) {
    const auto p = parse(c.text);
    ASSERT_EQ(p.issues.errors().size(), 1u) << c.text << "\n" << p.issues.str();
    EXPECT_EQ(p.issues.errors()[0].path, c.path) << p.issues.str();
    EXPECT_NE(p.issues.errors()[0].message.find(c.words), std::string::npos) << p.issues.str();
  }
}

}  // namespace
}  // namespace hydro::core
