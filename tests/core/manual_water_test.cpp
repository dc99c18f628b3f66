// Manual water obeys what limits an automatic fill (issue 20, item 4): a
// trusted and settled level, the room below level.high_l (inside the
// bucket), and level.max_fill_per_hour_s shared with the automatic fills.
// Manual pH and AB doses need a trusted volume too when the level sensor is
// in use: a dose's effect scales with it.
#include <gtest/gtest.h>

#include <functional>
#include <string>

#include "rig.hpp"

namespace hydro::core::testing {
namespace {

struct ManualCase {
  const char* name;
  std::function<void(ControllerConfig&)> config;
  std::function<void(Rig&)> setup;  // after 30 s of readings
  Pump pump;
  int pulse_ms;
  const char* error;  // nullptr: accepted
};

void sonar_fails(Rig& r) {
  r.plant.sonar_na = true;
  ASSERT_TRUE(r.run_until([&] { return r.open_alarm("sensor_volume").has_value(); }, 120));
}
void sudden_drop(Rig& r) {
  r.plant.volume_l = 12;
  ASSERT_TRUE(r.run_until([&] { return r.open_alarm("level_implausible").has_value(); }, 900));
}
void level_off(ControllerConfig& c) { c.level.enabled = false; }
void at_22_5_l(Rig& r) {  // less than the sonar's 3 L spike limit above the 20 L
  r.plant.volume_l = 22.5;
  r.run_s(30);
}

// The toy plant holds 20 L; the water pump gives 100 mL/s; high_l is 24 L.
const ManualCase kCases[] = {
    {"WaterFits", nullptr, nullptr, Pump::water, 30000, nullptr},
    {"WaterSonarFaulty", nullptr, sonar_fails, Pump::water, 1000, "level sensor is faulty"},
    {"PhUpSonarFaulty", nullptr, sonar_fails, Pump::ph_up, 300, "the volume is unknown"},
    {"AbSonarFaulty", nullptr, sonar_fails, Pump::ab_mix, 300, "the volume is unknown"},
    {"WaterImplausibleLevel", nullptr, sudden_drop, Pump::water, 1000, "level_implausible"},
    {"WaterLevelControlOff", level_off, nullptr, Pump::water, 1000, "level control is off"},
    {"PhUpLevelControlOff", level_off, nullptr, Pump::ph_up, 300, nullptr},
    {"WaterPastHighMark", nullptr, at_22_5_l, Pump::water, 30000,
     "past level.high_l 24 L: at most"},
    {"WaterBelowHighMark", nullptr, at_22_5_l, Pump::water, 9000, nullptr},
    {"WaterHourlyLimit", [](ControllerConfig& c) { c.level.max_fill_per_hour_s = 20; }, nullptr,
     Pump::water, 25000, "level.max_fill_per_hour_s"},
    {"WaterLevelNotSettled", nullptr,
     [](Rig& r) {
       r.plant.sonar_noise_us = 40;  // +-0.5 L
       r.run_s(10);
     },
     Pump::water, 1000, "has not settled"},
};

// One table, one test: scripts/mutate.sh names the test a rule's mutant must fail.
TEST(ManualDose, EachRuleRefusesWithItsReason) {
  for (const auto& c : kCases) {
    SCOPED_TRACE(c.name);
    auto cfg = test_config();
    if (c.config) c.config(cfg);
    Rig r(cfg);
    r.start();
    r.run_s(30);
    if (c.setup) c.setup(r);
    const auto res = r.c.manual_dose(r.now, c.pump, c.pulse_ms);
    if (c.error == nullptr) {
      EXPECT_TRUE(res.ok) << res.error;
      continue;
    }
    EXPECT_FALSE(res.ok);
    EXPECT_NE(res.error.find(c.error), std::string::npos) << res.error;
    EXPECT_TRUE(res.actions.empty());
  }
}

// A pump faster than water.ml_per_s says: the dose fits on paper, and the
// level reaching high_l stops it, as an automatic chunk stops at the target.
TEST(ManualWater, StopsAtTheHighMark) {
  Rig r;
  r.plant.water_l_per_ms = 0.0003;  // 300 mL/s against the 100 configured
  r.start();
  r.run_s(30);
  auto res = r.c.manual_dose(r.now, Pump::water, 30000);  // 3 L on paper, 9 L in fact
  ASSERT_TRUE(res.ok) << res.error;
  r.handle(res.actions);
  r.run_s(60);
  EXPECT_EQ(r.stops, 1);
  EXPECT_LT(r.plant.volume_l, 24.0 + 0.3 * 3);  // the filter's lag at 0.3 L/s
  EXPECT_LT(r.plant.volume_l, 25.0);
}

// Manual and automatic water share level.max_fill_per_hour_s: an automatic
// fill of about 30 s, then manual water up to the 40 s, then a fill that
// finds nothing left.
TEST(ManualWater, TheHourlyLimitHoldsAcrossManualAndAutomaticFills) {
  auto cfg = test_config();
  cfg.level.max_fill_per_hour_s = 40;
  Rig r(cfg);
  r.plant.volume_l = 17;
  r.start();
  ASSERT_TRUE(r.run_until([&] { return !r.fills.empty(); }, 900));
  ASSERT_EQ(r.fills[0].outcome, FillOutcome::target_reached);
  ASSERT_GT(r.total_ms(Pump::water), 25000);
  r.run_s(60);
  const auto over = r.c.manual_dose(r.now, Pump::water, 15000);  // fits below high_l
  EXPECT_FALSE(over.ok);
  EXPECT_NE(over.error.find("max_fill_per_hour_s"), std::string::npos) << over.error;
  const auto left = static_cast<int>(40000 - r.total_ms(Pump::water));
  auto rest = r.c.manual_dose(r.now, Pump::water, left);
  ASSERT_TRUE(rest.ok) << rest.error;
  r.handle(rest.actions);
  r.run_s(60);
  // A drop the grower says is real makes a fill due: it finds no time left.
  r.plant.volume_l = 14;
  ASSERT_TRUE(r.run_until([&] { return r.open_alarm("level_implausible").has_value(); }, 900));
  r.handle(r.c.ack_alarm(r.now, *r.open_alarm("level_implausible")).actions);
  ASSERT_TRUE(r.run_until([&] { return r.alarm_raised("fill_hourly_limit"); }, 900));
  EXPECT_EQ(r.total_ms(Pump::water), 40000);
}

// Plain tests beside the table for the rules one guard alone keeps (the
// settled check also refuses a faulty sonar): their mutants must fail them.
TEST(ManualWater, RefusedWhileTheLevelIsImplausible) {
  Rig r;
  r.start();
  r.run_s(30);
  sudden_drop(r);
  const auto res = r.c.manual_dose(r.now, Pump::water, 1000);
  EXPECT_FALSE(res.ok);
  EXPECT_NE(res.error.find("level_implausible"), std::string::npos) << res.error;
}

TEST(ManualDose, RefusedWhileTheVolumeIsUnknown) {
  Rig r;
  r.start();
  r.run_s(30);
  sonar_fails(r);
  for (Pump p : {Pump::ph_up, Pump::ph_down, Pump::ab_mix}) {
    const auto res = r.c.manual_dose(r.now, p, 300);
    EXPECT_FALSE(res.ok) << to_string(p);
    EXPECT_NE(res.error.find("the volume is unknown"), std::string::npos) << res.error;
  }
}

}  // namespace
}  // namespace hydro::core::testing
