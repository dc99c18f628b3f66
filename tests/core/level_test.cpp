// The level sensor is not believed blindly (issue 11): a drop faster than
// anything can drain the reservoir is a sonar fault, not a fill, and a fill
// never pumps more than the bucket can take above the volume it started from.
#include <gtest/gtest.h>

#include "rig.hpp"

namespace hydro::core::testing {
namespace {

bool open(const Rig& r, const char* code) { return r.open_alarm(code).has_value(); }

// echo_us 24000 read as 0 L while no pump ran: hydrod used to fill it.
TEST(LevelPlausibility, ASuddenDropIsASonarFaultNotAFill) {
  Rig r;
  r.start();
  r.run_s(120);
  ASSERT_FALSE(open(r, "level_implausible"));
  r.plant.volume_l = 0.5;  // what the sonar now sees
  ASSERT_TRUE(r.run_until([&] { return open(r, "level_implausible"); }, 900));
  r.run_s(600);
  EXPECT_TRUE(r.pulses_of(Pump::water).empty());
  // The echo comes back: the alarm clears itself, and still nothing is pumped.
  r.plant.volume_l = 20;
  ASSERT_TRUE(r.run_until([&] { return !open(r, "level_implausible"); }, 900));
  r.run_s(300);
  EXPECT_TRUE(r.pulses_of(Pump::water).empty());
}

TEST(LevelPlausibility, AnAcknowledgedDropIsTrustedAndFilledWithinTheBucket) {
  Rig r;
  r.start();
  r.run_s(120);
  r.plant.volume_l = 12;
  ASSERT_TRUE(r.run_until([&] { return open(r, "level_implausible"); }, 900));
  ASSERT_TRUE(r.pulses_of(Pump::water).empty());
  r.handle(r.c.ack_alarm(r.now, *r.open_alarm("level_implausible")).actions);
  ASSERT_TRUE(r.run_until([&] { return !r.pulses_of(Pump::water).empty(); }, 600));
  ASSERT_TRUE(r.run_until([&] { return r.c.state() == CycleState::mixing; }, 900));
  EXPECT_FALSE(open(r, "level_implausible"));
  EXPECT_GE(r.plant.volume_l, 19.9);
}

TEST(LevelPlausibility, ASlowDropIsPlantsAndEvaporationAndIsFilled) {
  Rig r;
  r.start();
  // 4 L/h, under max_drop_l_per_h, until the low mark is passed.
  for (int minute = 0; minute < 40 && r.pulses_of(Pump::water).empty(); ++minute) {
    r.plant.volume_l -= 4.0 / 60;
    r.run_s(60);
  }
  ASSERT_TRUE(r.run_until([&] { return !r.pulses_of(Pump::water).empty(); }, 900));
  EXPECT_FALSE(r.alarm_raised("level_implausible"));
}

// The sonar sees the level rise at a fifth of what the pump delivers (or
// the supply is slower than calibrated: the controller cannot tell). It
// stops once it pumped the bucket's room at water.ml_per_s.
TEST(LevelPlausibility, AFillNeverPumpsMoreThanTheBucketHoldsAboveItsStart) {
  Rig r;
  r.plant.volume_l = 18.0;
  r.plant.water_l_per_ms = 0.00002;
  r.start();
  ASSERT_TRUE(r.run_until([&] { return r.alarm_raised("fill_capacity"); }, 900));
  const auto cfg = test_config();
  const auto& water = cfg.dosing.pumps[index(Pump::water)];
  const double room_ms = (cfg.level.reservoir.capacity_l - 18.0) * 1e6 / water.ml_per_s;
  EXPECT_LE(static_cast<double>(r.total_ms(Pump::water)), room_ms + 500);  // the settled start may read 18.0 +- 0.05 L
  EXPECT_GE(static_cast<double>(r.total_ms(Pump::water)), room_ms - 2000);
  EXPECT_FALSE(r.alarm_raised("fill_timeout"));
  const auto n = r.pulses_of(Pump::water).size();
  r.run_s(600);
  EXPECT_EQ(r.pulses_of(Pump::water).size(), n) << "the water pump is locked out";
}

}  // namespace
}  // namespace hydro::core::testing
