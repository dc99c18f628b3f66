#include <gtest/gtest.h>

#include <cmath>
#include <ostream>
#include <stdexcept>
#include <string>
#include <utility>

#include "hydro/reservoir/chemistry.hpp"
#include "hydro/reservoir/reservoir.hpp"
#include "hydro/reservoir/table2.hpp"

namespace hydro::reservoir {

// Readable test names in ctest instead of byte dumps.
void PrintTo(const Table2Step& s, std::ostream* os) { *os << "experiment " << s.experiment << " step " << s.step; }

namespace {

// Calibration: every Table II step, dosed as in the paper and mixed 60 s.
// Tolerances: 0.15 pH (the fit's worst step is 0.14; the paper's own step
// to step scatter is larger) and 6 % TDS (experiment 5 has the lowest AB
// gain of the six, 0.218 ppm/ms against the fitted 0.24).
class Table2Calibration : public ::testing::TestWithParam<Table2Step> {};

TEST_P(Table2Calibration, ModelMatchesPaperAfterOneStep) {
  const auto& s = GetParam();
  const auto r = replay(ReservoirParams{}, s);
  EXPECT_NEAR(r.ph, s.ph_after, 0.15) << "experiment " << s.experiment << " step " << s.step;
  EXPECT_NEAR(r.tds_ppm, s.tds_after_ppm, 0.06 * s.tds_after_ppm)
      << "experiment " << s.experiment << " step " << s.step;
}

INSTANTIATE_TEST_SUITE_P(PaperTable2, Table2Calibration, ::testing::ValuesIn(kTable2),
                         [](const ::testing::TestParamInfo<Table2Step>& p) {
                           return "exp" + std::to_string(p.param.experiment) + "_step" +
                                  std::to_string(p.param.step);
                         });

TEST(Reservoir, AbMixBarelyMovesPhInBand) {
  for (const auto& s : kTable2) {
    if (s.ph_up_ms > 0 || s.ph_down_ms > 0) continue;
    EXPECT_NEAR(replay(ReservoirParams{}, s).ph, s.ph_before, 0.05) << "experiment " << s.experiment;
  }
}

TEST(Reservoir, TitrationIsMonotonicAndBends) {
  // Equal pH Up doses from pH 4 raise the pH every time, by unequal steps:
  // the curve is a titration curve, not a line.
  Reservoir r(ReservoirParams{}, 4.0, 1000.0, 20.0);
  double prev = r.ph();
  double smallest = 1e9;
  double largest = 0.0;
  for (int i = 0; i < 12; ++i) {
    r.set_pump(Channel::ph_up, true);
    r.step(0.3);
    r.set_pump(Channel::ph_up, false);
    const double now = r.ph();
    ASSERT_GT(now, prev);
    smallest = std::fmin(smallest, now - prev);
    largest = std::fmax(largest, now - prev);
    prev = now;
  }
  EXPECT_GT(largest, 1.5 * smallest);
}

TEST(Reservoir, ProbeLagsAndSixtySecondsOfMixingIsEnough) {
  Reservoir r(ReservoirParams{}, 7.5, 1000.0, 20.0);
  r.set_pump(Channel::ph_down, true);
  r.step(1.0);
  r.set_pump(Channel::ph_down, false);
  const double bulk = r.ph();
  ASSERT_LT(bulk, 6.9);
  r.step(5.0);
  EXPECT_GT(r.probe_ph() - bulk, 0.2 * (7.5 - bulk)) << "5 s after the dose the probe still lags";
  r.step(55.0);
  EXPECT_NEAR(r.probe_ph(), r.ph(), 0.01);
}

TEST(Reservoir, WaterPumpFillsAt360LitresPerHour) {
  ReservoirParams p;
  p.evaporation_l_per_h = 0.0;
  p.uptake_l_per_h = 0.0;
  Reservoir r(p, 6.0, 1000.0, 19.0);
  r.set_pump(Channel::water, true);
  r.step(10.0);
  EXPECT_NEAR(r.volume_l(), 20.0, 1e-9);
  EXPECT_NEAR(r.delivered_l(Channel::water), 1.0, 1e-9);
  // Mass balance: 19 L at 1000 ppm + 1 L of supply water.
  EXPECT_NEAR(r.tds_ppm(), (19.0 * 1000.0 + p.fresh_water.tds_ppm) / 20.0, 1e-6);
}

TEST(Reservoir, SupplyEmptyAndBottleEmptyRunWithoutEffect) {
  ReservoirParams p;
  p.evaporation_l_per_h = 0.0;
  p.uptake_l_per_h = 0.0;
  Reservoir r(p, 6.0, 1000.0, 19.0);
  Faults f;
  f.supply_empty = true;
  f.bottle_empty[static_cast<std::size_t>(Channel::ph_up)] = true;
  r.set_faults(f);
  r.set_pump(Channel::water, true);
  r.set_pump(Channel::ph_up, true);
  r.step(10.0);
  EXPECT_DOUBLE_EQ(r.volume_l(), 19.0);
  EXPECT_NEAR(r.ph(), 6.0, 1e-9);
  EXPECT_DOUBLE_EQ(r.delivered_l(Channel::ph_up), 0.0);
}

TEST(Reservoir, OverflowSpillsAtTheRim) {
  Reservoir r(ReservoirParams{}, 6.0, 1000.0, 24.5);
  r.set_pump(Channel::water, true);
  r.step(60.0);
  EXPECT_DOUBLE_EQ(r.volume_l(), 25.0);
  EXPECT_GT(r.overflow_l(), 5.0);
}

struct LossCase {
  const char* name;
  double evaporation_l_per_h;
  double uptake_l_per_h;
  double tds_after_ppm;  // from 1000 ppm in 20 L after an hour
};

class Losses : public ::testing::TestWithParam<LossCase> {};

// Evaporation takes pure water and concentrates; uptake takes solution as
// it is. Neither moves the pH of a buffered solution much.
TEST_P(Losses, RemoveALitreInAnHour) {
  const auto c = GetParam();
  ReservoirParams p;
  p.evaporation_l_per_h = c.evaporation_l_per_h;
  p.uptake_l_per_h = c.uptake_l_per_h;
  Reservoir r(p, 6.0, 1000.0, 20.0);
  r.step(3600.0);
  EXPECT_NEAR(r.volume_l(), 19.0, 1e-9);
  EXPECT_NEAR(r.tds_ppm(), c.tds_after_ppm, 1e-6);
}

INSTANTIATE_TEST_SUITE_P(Kinds, Losses,
                         ::testing::Values(LossCase{"evaporation", 1.0, 0.0, 1000.0 * 20.0 / 19.0},
                                           LossCase{"uptake", 0.0, 1.0, 1000.0}),
                         [](const ::testing::TestParamInfo<LossCase>& p) { return p.param.name; });

TEST(Reservoir, SetOverridesAreFullyMixed) {
  Reservoir r(ReservoirParams{}, 6.0, 1000.0, 20.0);
  r.set_ph(8.2);
  r.set_tds_ppm(450.0);
  r.set_volume_l(18.0);
  EXPECT_NEAR(r.ph(), 8.2, 1e-9);
  EXPECT_NEAR(r.probe_ph(), 8.2, 1e-9);
  EXPECT_NEAR(r.probe_tds_ppm(), 450.0, 1e-9);
  EXPECT_DOUBLE_EQ(r.volume_l(), 18.0);
}

struct BadState {
  const char* what;
  double ph;
  double tds_ppm;
  double volume_l;
};

void PrintTo(const BadState& b, std::ostream* os) { *os << b.what; }
void PrintTo(const LossCase& c, std::ostream* os) { *os << c.name; }

class ReservoirRejects : public ::testing::TestWithParam<BadState> {};

TEST_P(ReservoirRejects, OutOfRangeState) {
  const auto& b = GetParam();
  EXPECT_THROW(Reservoir(ReservoirParams{}, b.ph, b.tds_ppm, b.volume_l), std::invalid_argument) << b.what;
}

INSTANTIATE_TEST_SUITE_P(Bad, ReservoirRejects,
                         ::testing::Values(BadState{"ph<0", -0.1, 500, 20}, BadState{"ph>14", 14.5, 500, 20},
                                           BadState{"ph nan", std::nan(""), 500, 20},
                                           BadState{"tds<0", 6, -1, 20}, BadState{"volume>cap", 6, 500, 26},
                                           BadState{"volume tiny", 6, 500, 0.1}));

TEST(Chemistry, InverseIsExact) {
  const ReservoirParams p;
  for (double scale : {0.0, 0.25, 1.0, 4.0, 100.0}) {
    auto buffers = p.buffers;
    for (auto& b : buffers) b.mol_per_l *= scale;
    for (double ph = 0.0; ph <= 14.0; ph += 0.125) {
      EXPECT_NEAR(equilibrium_ph(strong_base_for_ph(ph, buffers), buffers), ph, 1e-9) << "x" << scale;
      EXPECT_GT(buffer_capacity(ph, buffers), 0.0);
    }
  }
  // Beyond what any solution reaches: the ends of the range.
  EXPECT_EQ(equilibrium_ph(-100.0, p.buffers), kMinPh);
  EXPECT_EQ(equilibrium_ph(100.0, p.buffers), kMaxPh);
}

// dose_to inverts the charge balance: dosing exactly what it says, one
// bottle after the other, lands the bulk on the target, on the calibrated
// reservoir and on others, from acid and alkaline starts.
struct DoseCase {
  const char* name;
  Strengths strengths;
  double ph, tds_ppm, volume_l;
};
void PrintTo(const DoseCase& c, std::ostream* os) { *os << c.name; }
class DoseTo : public ::testing::TestWithParam<DoseCase> {};

TEST_P(DoseTo, DosingItLandsExactlyOnTheTarget) {
  const auto& c = GetParam();
  ReservoirParams p = with_strengths(ReservoirParams{}, c.strengths);
  p.evaporation_l_per_h = 0.0;
  p.uptake_l_per_h = 0.0;
  Reservoir r(p, c.ph, c.tds_ppm, c.volume_l);
  const auto dose = r.dose_to(6.0, 1225.0);
  EXPECT_EQ(dose.ph_up_l > 0.0, c.ph < 6.0);
  EXPECT_EQ(dose.ph_down_l > 0.0, c.ph > 6.0);
  EXPECT_EQ(dose.ab_mix_l > 0.0, c.tds_ppm < 1225.0);
  const double l_per_s = p.dosing_pump_l_per_h / 3600.0;
  for (const auto& [pump, litres] : {std::pair{Channel::ab_mix, dose.ab_mix_l}, std::pair{Channel::ph_up, dose.ph_up_l},
                                     std::pair{Channel::ph_down, dose.ph_down_l}}) {
    r.set_pump(pump, true);
    r.step(litres / l_per_s);
    r.set_pump(pump, false);
  }
  EXPECT_NEAR(r.ph(), 6.0, 1e-6);
  if (c.tds_ppm < 1225.0)
    EXPECT_NEAR(r.tds_ppm(), 1225.0, 1e-6);
  else
    EXPECT_LT(r.tds_ppm(), c.tds_ppm);  // only diluted by the pH dose
}

INSTANTIATE_TEST_SUITE_P(
    Plants, DoseTo,
    ::testing::Values(DoseCase{"calibrated_acid", {}, 4.5, 300, 20}, DoseCase{"calibrated_alkaline", {}, 9.46, 531, 20},
                      DoseCase{"soft_water", {0.25, 1, 1, 1}, 3.2, 1500, 12},
                      DoseCase{"hard_water_weak_bottles", {4, 0.5, 0.5, 2}, 10.8, 150, 24}),
    [](const ::testing::TestParamInfo<DoseCase>& i) { return std::string(i.param.name); });

TEST(Strengths, ScaleTheFittedValues) {
  const ReservoirParams base;
  const auto p = with_strengths(base, {2.0, 0.5, 1.5, 3.0});
  for (std::size_t i = 0; i < base.buffers.size(); ++i) {
    EXPECT_EQ(p.buffers[i].pka, base.buffers[i].pka);
    EXPECT_DOUBLE_EQ(p.buffers[i].mol_per_l, 2.0 * base.buffers[i].mol_per_l);
  }
  EXPECT_DOUBLE_EQ(p.ph_up.strong_base_mol_per_l, 0.5 * base.ph_up.strong_base_mol_per_l);
  EXPECT_DOUBLE_EQ(p.ph_down.strong_base_mol_per_l, 1.5 * base.ph_down.strong_base_mol_per_l);
  EXPECT_DOUBLE_EQ(p.ab_mix.solids_mg_per_l, 3.0 * base.ab_mix.solids_mg_per_l);
  EXPECT_DOUBLE_EQ(p.ab_mix.strong_base_mol_per_l, 3.0 * base.ab_mix.strong_base_mol_per_l);
  // Harder water needs more pH Up for the same step.
  Reservoir soft(with_strengths(base, {0.5, 1, 1, 1}), 4.5, 1000, 20);
  Reservoir hard(with_strengths(base, {2.0, 1, 1, 1}), 4.5, 1000, 20);
  EXPECT_GT(hard.dose_to(6.0, 1000).ph_up_l, 2.0 * soft.dose_to(6.0, 1000).ph_up_l);
}

TEST(Strengths, RejectFactorsThatMeanNothing) {
  EXPECT_THROW((void)with_strengths({}, {-0.1, 1, 1, 1}), std::invalid_argument);
  EXPECT_THROW((void)with_strengths({}, {1, 0, 1, 1}), std::invalid_argument);
  EXPECT_THROW((void)with_strengths({}, {1, 1, std::nan(""), 1}), std::invalid_argument);
  EXPECT_THROW((void)with_strengths({}, {1, 1, 1, -2}), std::invalid_argument);
  EXPECT_NO_THROW((void)with_strengths({}, {0, 1, 1, 1}));  // unbuffered water is a real thing
}

}  // namespace
}  // namespace hydro::reservoir
