// What no policy can do (tests/bench/control-bench/src/bound.cpp), checked on
// the reservoir model itself: the twin that reads the same, the runs the
// bound covers and the ones it must leave alone.
#include <gtest/gtest.h>

#include "hydro/bench/bench.hpp"
#include "hydro/reservoir/reservoir.hpp"

namespace hydro::bench {
namespace {

using reservoir::Channel;

double dosed(double buffer_scale, double ph_up_strength, double ph, double ms) {
  reservoir::Strengths s;
  s.buffer_scale = buffer_scale;
  s.ph_up_strength = ph_up_strength;
  reservoir::Reservoir r(reservoir::with_strengths({}, s), ph, 1000, 20);
  r.set_pump(Channel::ph_up, true);
  r.step(ms / 1000.0);
  return r.ph();
}

PlantSpec plant(double buffer_scale = 1, double ph_up = 1, double ph_down = 1) {
  PlantSpec p;
  p.strengths.buffer_scale = buffer_scale;
  p.strengths.ph_up_strength = ph_up;
  p.strengths.ph_down_strength = ph_down;
  return p;
}

// The argument on numbers: from pH 3, the calibrated plant and soft water
// (buffers x0.25) with a weaker pH Up (x0.8) read the same after the first
// dose; the second dose the calibrated plant needs to reach 5.5 would take
// the soft one far past the band.
TEST(Bound, ASoftTwinReadsTheSameAfterTheFirstDose) {
  const double calibrated = dosed(1, 1, 3.0, 403), twin = dosed(0.25, 0.8, 3.0, 403);
  EXPECT_NEAR(calibrated, 3.85, 0.02);
  EXPECT_NEAR(twin, calibrated, 0.02) << "one ADC count is 0.017 pH";
  EXPECT_LT(dosed(1, 1, calibrated, 1000), 5.5)
      << "1000 ms is not yet enough for the calibrated plant";
  EXPECT_GT(dosed(0.25, 0.8, twin, 1000), 8.5) << "and far too much for its twin";
}

TEST(Bound, FromAnExtremeStartThreePhDosesAreNeeded) {
  const core::Band band;
  EXPECT_TRUE(needs_three_ph_doses(plant(), {3.0, 1000, "grid"}, band));
  EXPECT_TRUE(needs_three_ph_doses(plant(1, 1, 2), {11.0, 1000, "grid"}, band))
      << "alkaline, pH Down x2";
}

TEST(Bound, ClaimsNothingWhereAPolicyCouldDoBetter) {
  const core::Band band;
  EXPECT_FALSE(needs_three_ph_doses(plant(), {6.0, 1000, "grid"}, band)) << "in band";
  EXPECT_FALSE(needs_three_ph_doses(plant(), {5.3, 1000, "grid"}, band))
      << "one safe dose lands it";
  EXPECT_FALSE(needs_three_ph_doses(plant(0.25), {3.0, 1000, "grid"}, band))
      << "the softest water has no softer twin";
  EXPECT_FALSE(needs_three_ph_doses(plant(), {3.0, 1000, "grid"}, band, 5.0))
      << "with pH units of overshoot allowed, two doses can do";
  PlantRanges narrow;
  narrow.buffer_min = 0.8;
  EXPECT_FALSE(needs_three_ph_doses(plant(), {3.0, 1000, "grid"}, band, 0.2, narrow))
      << "a reservoir known to be near the paper's";
}

// The bound counts the headline runs whose exact dose needs one cycle, for
// any policy's results (the oracle is the run's), and never a refill run.
TEST(Bound, CountsTheOracleOneRunsItCovers) {
  BenchResult r;
  r.policies = {"unavailable", "any"};
  r.unavailable = {"no config", ""};
  r.runs = {{plant(), {3.0, 1000, "grid"}, 1, std::nullopt},
            {plant(), {3.0, 1000, "grid"}, 2, std::nullopt},
            {plant(), {6.0, 1000, "grid"}, 3, std::nullopt},
            {plant(), {3.0, 1000, "grid"}, 4, StartSpec{4.5, 300, "demo"}}};
  RunResult one, two;
  one.oracle_cycles = 1;
  two.oracle_cycles = 2;
  r.results = {{}, {one, two, one, one}};
  const auto b = oracle_plus1_bound(r);
  EXPECT_EQ(b.runs, 3);
  EXPECT_EQ(b.beyond, 1);
  EXPECT_NEAR(b.pct, 200.0 / 3, 1e-9);
}

}  // namespace
}  // namespace hydro::bench
