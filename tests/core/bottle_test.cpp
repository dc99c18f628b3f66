// Knowing the bottles (docs/control.md, "Know the bottles"): the mL each dose
// takes from its stated bottle, the use per day over the trailing window,
// days left, bottle_low_ / bottle_empty_<pump>, refill and set, and their
// persistence. On the toy plant and a virtual clock; the dry-bottle check
// that needs the learned response runs on the reservoir model
// (adaptive_test.cpp).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "rig.hpp"

namespace hydro::core {
namespace {

using namespace hydro::core::testing;

constexpr double kMlPerS = 55.6;  // the default pump: 200 L/h

// A rig in band (nothing doses by itself) with `size_ml` stated for pH Up.
struct BottleRig : Rig {
  explicit BottleRig(std::optional<double> size_ml, ControllerConfig cfg = test_config())
      : Rig(cfg) {
    // The doses move nothing: the plant stays in band, so nothing doses by
    // itself between the manual doses.
    plant.ph_per_up_ms = plant.ph_per_down_ms = plant.ph_per_ab_ms = plant.ppm_per_ab_ms = 0;
    start();
    run_s(20);
    if (size_ml) {
      auto r = c.set_bottle(now, Pump::ph_up, size_ml);
      EXPECT_TRUE(r.ok) << r.error;
      handle(r.actions);
      bottle_events = count_bottle_events(r.actions);
    }
  }
  static int count_bottle_events(const Actions& a) {
    return static_cast<int>(std::count_if(a.begin(), a.end(), [](const Action& x) {
      return std::holds_alternative<BottleEvent>(x);
    }));
  }
  void dose(Pump p, int ms) {
    auto r = c.manual_dose(now, p, ms);
    ASSERT_TRUE(r.ok) << r.error;
    handle(r.actions);
    run_s(ms / 1000.0 + 2);
  }
  BottleStatus bottle(Pump p = Pump::ph_up) { return c.status(now).bottles[index(p)]; }
  int bottle_events = 0;
};

TEST(Bottles, DosesTakeTheirMlFromTheStatedBottle) {
  struct Case {
    double size_ml;
    std::vector<int> doses_ms;
    double remaining_ml;
    bool low, empty;
  };
  const Case cases[] = {
      {500, {1000}, 500 - kMlPerS, false, false},
      {500, {1000, 1000, 1000, 1000, 1000}, 500 - 5 * kMlPerS, false, false},
      // 20 % of 500 mL is 100 mL: 7 doses leave 110.8, 8 leave 55.2.
      {500, {1000, 1000, 1000, 1000, 1000, 1000, 1000, 1000}, 500 - 8 * kMlPerS, true, false},
      {100, {1000, 1000}, 0, false, true},  // used up (clamped at 0): empty, not low
  };
  for (const auto& k : cases) {
    BottleRig r(k.size_ml);
    EXPECT_EQ(r.bottle_events, 1);
    for (int ms : k.doses_ms) r.dose(Pump::ph_up, ms);
    const auto b = r.bottle();
    ASSERT_TRUE(b.remaining_ml);
    EXPECT_NEAR(*b.remaining_ml, k.remaining_ml, 1e-6) << k.size_ml << " mL, " << k.doses_ms.size();
    EXPECT_EQ(r.open_alarm("bottle_low_ph_up").has_value(), k.low) << k.doses_ms.size() << " doses";
    EXPECT_EQ(r.open_alarm("bottle_empty_ph_up").has_value(), k.empty) << k.doses_ms.size();
    EXPECT_FALSE(r.c.status(r.now).pumps[index(Pump::ph_up)].locked_out)
        << "a tracked empty bottle is no lockout: ml_per_s may be off";
    EXPECT_FALSE(r.bottle(Pump::ph_down).size_ml) << "only pH Up's size was stated";
  }
}

TEST(Bottles, LowAlarmNamesTheDaysLeft) {
  BottleRig r(250);
  for (int i = 0; i < 4; ++i) r.dose(Pump::ph_up, 1000);  // 222.4 mL in the first hour
  ASSERT_TRUE(r.open_alarm("bottle_low_ph_up"));
  const auto& a = r.c.persistent().alarms.back();
  // 222.4 mL over the 1 h floor of the window is 5338 mL/day: 0.005 days left.
  EXPECT_NE(a.message.find("28 mL of 250 mL left"), std::string::npos) << a.message;
  EXPECT_NE(a.message.find("days at 5338 mL/day"), std::string::npos) << a.message;
  EXPECT_FALSE(a.latched);
}

TEST(Bottles, UsePerDayOverTheTrailingThreeDays) {
  struct Case {
    std::vector<double> dose_at_h;  // hours after the start, one 1000 ms dose each
    double now_h;
    double use_ml_per_day;
  };
  const Case cases[] = {
      {{}, 10, 0},
      {{0.5}, 0.6, kMlPerS * 24},  // the window is at least an hour
      {{1, 2}, 24, 2 * kMlPerS},   // a day since tracking began
      {{1, 30, 60}, 72, 3 * kMlPerS / 3},
      {{1, 30, 60}, 100, 2 * kMlPerS / 3},  // the first dose left the window
      {{1}, 200, 0},
  };
  for (const auto& k : cases) {
    BottleRig r(100000);
    const std::int64_t t0 = r.now.wall_ms - 20000;  // the rig's start
    for (double h : k.dose_at_h) {
      r.now.wall_ms = t0 + static_cast<std::int64_t>(h * 3600000);
      r.dose(Pump::ph_up, 1000);
    }
    r.now.wall_ms = t0 + static_cast<std::int64_t>(k.now_h * 3600000);
    const auto b = r.bottle();
    EXPECT_NEAR(b.use_ml_per_day, k.use_ml_per_day, 0.5)
        << k.dose_at_h.size() << " doses, " << k.now_h << " h";
    if (k.use_ml_per_day > 0) {
      ASSERT_TRUE(b.days_left);
      EXPECT_NEAR(*b.days_left, *b.remaining_ml / b.use_ml_per_day, 1e-9);
    } else {
      EXPECT_FALSE(b.days_left);
    }
  }
}

TEST(Bottles, RefusedDoseIsRefunded) {
  BottleRig r(500);
  auto d = r.c.manual_dose(r.now, Pump::ph_up, 1000);
  ASSERT_TRUE(d.ok);
  const auto id = std::get<SendPulse>(d.actions.front()).dose_id;
  EXPECT_NEAR(*r.bottle().remaining_ml, 500 - kMlPerS, 1e-9);
  EXPECT_NEAR(*std::get<SendPulse>(d.actions.front()).bottle_remaining_ml, 500 - kMlPerS, 1e-9)
      << "the dose's record names the bottle after it";
  r.handle(r.c.on_pulse_rejected(r.now, id, "ERR busy"));
  EXPECT_NEAR(*r.bottle().remaining_ml, 500, 1e-9);
  EXPECT_NEAR(r.bottle().use_ml_per_day, 0, 1e-9);
}

TEST(Bottles, RefillGoesBackToTheLastStatedSize) {
  BottleRig none(std::nullopt);
  const auto refused = none.c.set_bottle(none.now, Pump::ph_up, std::nullopt);
  EXPECT_FALSE(refused.ok);
  EXPECT_NE(refused.error.find("bottle set ph_up"), std::string::npos) << refused.error;
  EXPECT_FALSE(none.c.set_bottle(none.now, Pump::water, 100.0).ok);
  EXPECT_FALSE(none.c.set_bottle(none.now, Pump::ph_up, -1.0).ok);

  BottleRig r(100);
  r.dose(Pump::ph_up, 1000);
  r.dose(Pump::ph_up, 1000);
  ASSERT_TRUE(r.open_alarm("bottle_empty_ph_up"));
  auto refill = r.c.set_bottle(r.now, Pump::ph_up, std::nullopt);
  ASSERT_TRUE(refill.ok);
  r.handle(refill.actions);
  EXPECT_EQ(BottleRig::count_bottle_events(refill.actions), 1);
  const auto ev = std::find_if(refill.actions.begin(), refill.actions.end(), [](const Action& a) {
    return std::holds_alternative<BottleEvent>(a);
  });
  EXPECT_EQ(std::get<BottleEvent>(*ev).change, BottleChange::refill);
  EXPECT_DOUBLE_EQ(*r.bottle().remaining_ml, 100);
  EXPECT_FALSE(r.open_alarm("bottle_empty_ph_up"));
  EXPECT_FALSE(r.open_alarm("bottle_low_ph_up"));
  // A new size is a new full bottle.
  auto set = r.c.set_bottle(r.now, Pump::ph_up, 1000.0);
  ASSERT_TRUE(set.ok);
  EXPECT_DOUBLE_EQ(*r.bottle().remaining_ml, 1000);
}

TEST(Bottles, PercentZeroNeverWarnsLow) {
  auto cfg = test_config();
  cfg.dosing.bottle_low_pct = 0;
  BottleRig r(200, cfg);
  r.dose(Pump::ph_up, 2000);
  r.dose(Pump::ph_up, 1000);  // 33 mL left
  EXPECT_FALSE(r.open_alarm("bottle_low_ph_up"));
  EXPECT_FALSE(r.bottle().low_ml);
}

TEST(Bottles, SurviveARestart) {
  BottleRig r(500);
  r.dose(Pump::ph_up, 1000);
  r.dose(Pump::ab_mix, 1000);
  const auto saved =
      persistent_state_from_json(nlohmann::json::parse(to_json(r.c.persistent()).dump()));
  Controller again(test_config(), paper_like_fis, saved);
  const auto s = again.status(r.now);
  EXPECT_NEAR(*s.bottles[index(Pump::ph_up)].remaining_ml, 500 - kMlPerS, 1e-9);
  EXPECT_NEAR(s.bottles[index(Pump::ab_mix)].use_ml_per_day, r.bottle(Pump::ab_mix).use_ml_per_day,
              1e-9);
  EXPECT_FALSE(s.bottles[index(Pump::ab_mix)].size_ml);

  // Bad bottles in a state file name the field.
  auto j = to_json(r.c.persistent());
  j["bottles"]["ph_up"]["remaining_ml"] = 600;
  EXPECT_THROW(
      {
        try {
          (void)persistent_state_from_json(j);
        } catch (const std::runtime_error& e) {
          EXPECT_NE(std::string(e.what()).find("bottles.ph_up.remaining_ml"), std::string::npos)
              << e.what();
          throw;
        }
      },
      std::runtime_error);
  // A state written before the bottles loads with nothing stated.
  auto old = to_json(r.c.persistent());
  old.erase("bottles");
  EXPECT_FALSE(persistent_state_from_json(old).bottles[index(Pump::ph_up)].size_ml);
}

// A wall clock stepped back (NTP correcting a clock that ran ahead) must not
// grow the hourly use list past the window: a state that restore refuses
// would keep hydrod from starting.
TEST(Bottles, AClockSteppedBackStillSavesAStateThatLoads) {
  BottleRig r(100000);
  const std::int64_t t0 = r.now.wall_ms;
  for (int round = 0; round < 3; ++round) {
    r.now.wall_ms = t0;  // back to the start, each round
    for (int h = 0; h < 60; ++h) {
      r.now.wall_ms += 3'600'000;
      r.dose(Pump::ph_up, 100);
    }
  }
  const auto j = nlohmann::json::parse(to_json(r.c.persistent()).dump());
  EXPECT_LE(j["bottles"]["ph_up"]["use"].size(), 72u);
  EXPECT_NO_THROW((void)persistent_state_from_json(j)) << j["bottles"]["ph_up"].dump();
  EXPECT_GT(r.bottle().use_ml_per_day, 0);
}

TEST(Bottles, PendingDoseOfACrashIsTakenFromTheBottle) {
  BottleRig r(500);
  auto ps = r.c.persistent();
  Controller again(test_config(), paper_like_fis, ps);
  again.on_start(r.now, {{ps.last_dose_id + 1, Pump::ph_up, 1000, kMlPerS, r.now.wall_ms}});
  EXPECT_NEAR(*again.status(r.now).bottles[index(Pump::ph_up)].remaining_ml, 500 - kMlPerS, 1e-9);
}

}  // namespace
}  // namespace hydro::core
