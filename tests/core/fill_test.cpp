// How a fill ends is a typed action (issue 10): every fill the core starts is
// closed by exactly one FillFinished, right after the transition out of
// `filling`, with the outcome that ended it. The app used to guess it from
// the cycle event's wording and recorded no_rise and hourly_limit as timeout.
#include <gtest/gtest.h>

#include <ostream>
#include <string>

#include "rig.hpp"

namespace hydro::core::testing {
namespace {

struct FillCase {
  const char* name;
  std::function<void(ControllerConfig&)> config;
  std::function<void(Rig&)> setup;     // before start
  std::function<void(Rig&)> midway;    // once the first water pulse runs
  FillOutcome outcome;
  const char* alarm;  // raised with it, or nullptr
  friend void PrintTo(const FillCase& c, std::ostream* os) { *os << c.name; }
};

class FillOutcomes : public ::testing::TestWithParam<FillCase> {};

TEST_P(FillOutcomes, EachFillEndsOnceWithWhatEndedIt) {
  const auto& c = GetParam();
  auto cfg = test_config();
  if (c.config) c.config(cfg);
  Rig r(cfg);
  c.setup(r);
  r.start();
  ASSERT_TRUE(r.run_until([&] { return !r.pulses_of(Pump::water).empty(); }, 120));
  if (c.midway) c.midway(r);
  ASSERT_TRUE(r.run_until([&] { return !r.fills.empty(); }, 1200));
  r.run_s(5);
  ASSERT_EQ(r.fills.size(), 1u);
  EXPECT_EQ(r.fills[0].outcome, c.outcome) << to_string(r.fills[0].outcome);
  EXPECT_TRUE(r.fills[0].volume_l.has_value() || c.outcome == FillOutcome::stopped);
  if (c.alarm) {
    EXPECT_TRUE(r.alarm_raised(c.alarm));
  }
  // Started right after the transition into filling, finished right after
  // the one out of it.
  int started = 0;
  for (std::size_t i = 0; i < r.log.size(); ++i) {
    if (r.log[i] == "fill_started") {
      ++started;
      ASSERT_GT(i, 0u);
      EXPECT_NE(r.log[i - 1].find("-> filling"), std::string::npos) << r.log[i - 1];
    }
    if (r.log[i].rfind("fill_finished", 0) == 0) {
      ASSERT_GT(i, 0u);
      EXPECT_NE(r.log[i - 1].find("cycle filling -> "), std::string::npos) << r.log[i - 1];
    }
  }
  EXPECT_EQ(started, 1);
}

const FillCase kCases[] = {
    {"TargetReached", nullptr, [](Rig& r) { r.plant.volume_l = 17.5; }, nullptr,
     FillOutcome::target_reached, nullptr},
    {"EmptySupply", nullptr,
     [](Rig& r) {
       r.plant.volume_l = 17.0;
       r.plant.empty[index(Pump::water)] = true;
     },
     nullptr, FillOutcome::no_rise, "fill_no_rise"},
    {"SlowSupply", [](ControllerConfig& c) { c.level.reservoir.capacity_l = 60; },
     [](Rig& r) {
       r.plant.volume_l = 10.0;
       r.plant.water_l_per_ms = 0.00002;
     },
     nullptr, FillOutcome::timeout, "fill_timeout"},
    {"HourlyLimit",
     [](ControllerConfig& c) {
       c.level.max_fill_s = 200;
       c.level.max_fill_per_hour_s = 100;
       c.level.reservoir.capacity_l = 60;
     },
     [](Rig& r) {
       r.plant.volume_l = 10.0;
       r.plant.water_l_per_ms = 0.00004;
     },
     nullptr, FillOutcome::hourly_limit, "fill_hourly_limit"},
    {"BucketCapacity", nullptr,
     [](Rig& r) {
       r.plant.volume_l = 18.0;
       r.plant.water_l_per_ms = 0.00002;
     },
     nullptr, FillOutcome::capacity, "fill_capacity"},
    {"PausedMidway", nullptr, [](Rig& r) { r.plant.volume_l = 12.0; },
     [](Rig& r) { r.handle(r.c.pause(r.now).actions); }, FillOutcome::stopped, nullptr},
    {"LinkLostMidway", nullptr, [](Rig& r) { r.plant.volume_l = 12.0; },
     [](Rig& r) { r.set_link(false); }, FillOutcome::stopped, nullptr},
};

INSTANTIATE_TEST_SUITE_P(Core, FillOutcomes, ::testing::ValuesIn(kCases),
                         [](const ::testing::TestParamInfo<FillCase>& i) { return i.param.name; });

}  // namespace
}  // namespace hydro::core::testing
