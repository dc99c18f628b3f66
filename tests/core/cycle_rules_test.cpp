// The controller's safety rules, each pinned by what it doses (not by what it
// says): no reversal inside the margin, both ways; a clock stepped back never
// reopens a day's budget; a dose keeps the budget left when it was planned; a
// spike never moves or blocks a dose. scripts/mutate.sh breaks each rule in
// turn and expects a test here to fail.
#include "rig.hpp"

namespace hydro::core {
namespace {

using namespace hydro::core::testing;

constexpr std::int64_t kMinuteMs = 60 * 1000;
constexpr std::int64_t kHourMs = 60 * kMinuteMs;
constexpr std::int64_t kMidnight = kStartWall + 18 * kHourMs;  // 2024-05-02T00:00:00Z

TEST(Cycle, NoReversalInsideTheMargin) {
  struct Case {
    const char* name;
    double start_ph;
    double Plant::*per_ms;  // strong enough to overshoot the band
    double per_ms_value;
    Pump first, reverse;
    double overshoot_min, overshoot_max;  // where the first dose leaves the pH
    const char* held;
    double beyond_margin_ph;  // 0.5 outside the band: beyond the 0.3 margin
  };
  const Case cases[] = {
      // 975 ms of pH Down overshoots to pH 5.27: 0.23 under the band.
      {"pH Down, then pH Up", 8.0, &Plant::ph_per_down_ms, 0.0028, Pump::ph_down, Pump::ph_up,
       5.2, 5.5, "pH Up held back", 5.0},
      // ~1000 ms of pH Up overshoots to pH 6.7: 0.2 over the band.
      {"pH Up, then pH Down", 4.5, &Plant::ph_per_up_ms, 0.0022, Pump::ph_up, Pump::ph_down,
       6.5, 6.8, "pH Down held back", 7.0},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    Rig r;
    r.plant.ph = c.start_ph;
    r.plant.*c.per_ms = c.per_ms_value;
    r.start();
    ASSERT_TRUE(r.run_until([&] { return !r.pulses_of(c.first).empty(); }, 60));
    r.run_s(400);
    EXPECT_GT(r.plant.ph, c.overshoot_min);
    EXPECT_LT(r.plant.ph, c.overshoot_max);
    EXPECT_TRUE(r.pulses_of(c.reverse).empty()) << "reversed within the margin";
    EXPECT_NE(r.c.status(r.now).cycle_detail.find(c.held), std::string::npos)
        << r.c.status(r.now).cycle_detail;
    r.plant.ph = c.beyond_margin_ph;
    ASSERT_TRUE(r.run_until([&] { return !r.pulses_of(c.reverse).empty(); }, 200));
    expect_no_up_and_down_in_one_cycle(r);
  }
}

// NTP or an operator may step the wall clock back, across midnight or within
// a day: the day's budget stays spent until a later day begins.
TEST(Caps, AClockSteppedBackNeverReopensTheDay) {
  struct Case {
    const char* name;
    std::int64_t start_wall_ms;
    std::int64_t step_back_ms;
  };
  const Case cases[] = {
      {"back across midnight", kMidnight + 5 * kMinuteMs, 10 * kMinuteMs},
      {"back within the day", kMidnight + 12 * kHourMs, 2 * kHourMs},
      {"back a whole day", kMidnight + 12 * kHourMs, 24 * kHourMs},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    Rig r(small_day_cap());
    r.now.wall_ms = c.start_wall_ms;
    r.plant.ph = 4.0;
    r.plant.empty[index(Pump::ph_up)] = true;  // pH never rises: the FIS keeps asking
    r.start();
    ASSERT_TRUE(r.run_until([&] { return r.total_ms(Pump::ph_up) == 3000; }, 900));
    r.now.wall_ms -= c.step_back_ms;
    // 15 min: the first case runs back over the same midnight, into the spent day.
    r.run_s(900);
    EXPECT_EQ(r.total_ms(Pump::ph_up), 3000) << "the clock step reopened the day's budget";
    EXPECT_EQ(r.c.persistent().today[index(Pump::ph_up)].ms, 3000);
    const auto m = r.c.manual_dose(r.now, Pump::ph_up, 100);
    EXPECT_FALSE(m.ok);
    EXPECT_NE(m.error.find("today's cap"), std::string::npos) << m.error;
    // A later day than the spent one opens a fresh budget.
    r.now.wall_ms = c.start_wall_ms + kDayMs;
    ASSERT_TRUE(r.run_until([&] { return r.total_ms(Pump::ph_up) > 3000; }, 300));
  }
}

// The daily cap clamps a dose when it is planned: the pulse sent is what was
// left of the budget then, even when the day rolls over before it is sent
// (a pH dose runs first and the AB mix dose goes out after midnight).
TEST(Caps, ADoseKeepsTheBudgetLeftWhenItWasPlanned) {
  struct Case {
    const char* name;
    std::int64_t start_wall_ms;  // the decision comes 5 s after the start
  };
  const Case cases[] = {
      {"planned and sent at noon", kMidnight + 12 * kHourMs},
      {"planned at 23:59:59, sent at 00:00:01", kMidnight - 6000},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    auto cfg = test_config();
    cfg.dosing.pumps[index(Pump::ab_mix)].max_day_ms = 4000;
    PersistentState ps;
    ps.day = local_day({0, c.start_wall_ms, 0});
    ps.today[index(Pump::ab_mix)] = {3500, 194.6};  // 500 ms left today
    Rig r(cfg, ps, [](double, double) { return FisOutput{2000, 0, 3000, true, false, true}; });
    r.now.wall_ms = c.start_wall_ms;
    r.plant.ph = 4.5;
    r.plant.tds_ppm = 800;
    r.start();
    ASSERT_TRUE(r.run_until([&] { return !r.pulses_of(Pump::ab_mix).empty(); }, 60));
    ASSERT_EQ(r.pulses.size(), 2u);
    EXPECT_EQ(r.pulses[0].pump, Pump::ph_up);
    EXPECT_EQ(r.pulses[0].pulse_ms, 2000);
    EXPECT_EQ(r.pulses[1].pulse_ms, 500) << "not what was left when the dose was planned";
    EXPECT_DOUBLE_EQ(r.pulses[1].volume_ml, 27.8);  // 0.5 s at 55.6 mL/s
  }
}

// Every third pH reading is wild (a pump's inrush on the probe's ground, say).
// The rejected readings never enter the median: the dose comes when the good
// readings settle and is what their median asks for. Were they let in, no
// window would ever settle and no dose would come.
TEST(Sensors, ADoseDuringASpikeUsesTheMedian) {
  struct Case {
    double ph;
    std::optional<int> ph_up_ms;  // 300 + (5.5 - pH) * 700 of the rig's FIS
  };
  const Case cases[] = {{5.2, 510}, {6.0, std::nullopt}};
  for (const auto& c : cases) {
    SCOPED_TRACE(c.ph);
    Rig r;
    r.plant.ph = c.ph;
    r.plant.ph_spikes = 3.0;  // would ask for the 2000 ms cap
    r.start();
    r.run_s(60);
    EXPECT_FALSE(r.alarm_raised("sensor_ph")) << "single spikes are not a faulty probe";
    EXPECT_FALSE(r.alarm_raised("readings_unsettled"));
    if (!c.ph_up_ms) {
      EXPECT_TRUE(r.pulses.empty());
      continue;
    }
    ASSERT_EQ(r.pulses.size(), 1u) << "no dose while the readings spiked";
    EXPECT_EQ(r.pulses[0].pump, Pump::ph_up);
    // One ADC count is 0.017 pH, 12 ms of this FIS.
    EXPECT_NEAR(r.pulses[0].pulse_ms, *c.ph_up_ms, 20);
  }
}

}  // namespace
}  // namespace hydro::core
