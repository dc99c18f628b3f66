// The engine against the paper, against brute-force integration, and its
// invariants on random readings.
#include <gtest/gtest.h>

#include <cmath>

#include "support.hpp"

namespace {

using hydro::fis::Dose;
using hydro::fis::DosingFis;
using hydro::fis::Fis;
using hydro::fis::Point;
using hydro::fis::Term;
using hydro::fis::testing::paper;
using hydro::fis::testing::random_readings;
using hydro::fis::testing::shipped;

struct Exact {
  double ph, tds, up, down, ab;
};

// Closed-form values (issue 2); 0 where the paper's rules do not fire.
const Exact kExact[] = {
    {4.54, 272, 689.091, 0, 4358.203},  {4.02, 272, 662.983, 0, 4423.144},
    {4.96, 1200, 772.941, 0, 0},        {10.55, 324, 0, 1800.944, 4262.410},
    {9.46, 531, 0, 1481.654, 3207.993}, {6.83, 1200, 0, 820.275, 0},
    {7.69, 1200, 0, 651.466, 0},        {6.35, 110, 0, 0, 4674.747},
    {6.09, 946, 0, 0, 1082.278},        {2.0, 100, 1704.714, 0, 4522.650},
    {12.5, 800, 0, 1856.227, 937.713},  {6.0, 1200, 0, 0, 0},
};

TEST(FisPaper, ExactValues) {
  for (const auto& e : kExact) {
    SCOPED_TRACE(testing::Message() << "pH " << e.ph << " TDS " << e.tds);
    const Dose d = paper()(e.ph, e.tds);
    EXPECT_NEAR(d.ph_up_ms, e.up, 5e-4);
    EXPECT_NEAR(d.ph_down_ms, e.down, 5e-4);
    EXPECT_NEAR(d.ab_mix_ms, e.ab, 5e-4);
    EXPECT_EQ(d.ph_up_fired, e.up > 0);
    EXPECT_EQ(d.ph_down_fired, e.down > 0);
    EXPECT_EQ(d.ab_mix_fired, e.ab > 0);
  }
}

TEST(FisPaper, SimulationValuesOfTheText) {
  // pH 4.54 -> 689.09 ms (the paper's simulation); 10.55/324 -> 1800.94 ms
  // (the paper's 1800.89 sampled the universe in 0.1 ms steps).
  EXPECT_NEAR(paper()(4.54, 272).ph_up_ms, 689.09, 0.005);
  EXPECT_NEAR(paper()(10.55, 324).ph_down_ms, 1800.94, 0.005);
}

// Table II as measured on the device: (pH, TDS) -> ms, -1 = not reported.
// Follow-up steps have no TDS reading; any TDS in [1050, 1400] gives the same.
struct Device {
  double ph, tds, up, down, ab;
};
const Device kTable2[] = {
    {6.35, 110, 0, 0, 4274},     {6.09, 946, 0, 0, 1083},     {4.02, 272, 663, 0, 4310},
    {4.96, 1200, 773, 0, -1},    {4.54, 117, 689, 0, 4370},   {10.55, 324, 0, 1786, 4261},
    {8.67, 1200, 0, 1085, -1},   {6.83, 1200, 0, 820, -1},    {9.46, 531, 0, 1481, 3212},
    {7.69, 1200, 0, 651, -1},
};

TEST(FisPaper, TableTwoDeviceValuesWithinTheirResiduals) {
  for (const auto& e : kTable2) {
    SCOPED_TRACE(testing::Message() << "pH " << e.ph << " TDS " << e.tds);
    const Dose d = paper()(e.ph, e.tds);
    EXPECT_NEAR(d.ph_up_ms, e.up, 40);
    EXPECT_NEAR(d.ph_down_ms, e.down, 40);
    // The paper reports a maximum AB-mix error of 400.69 ms (experiment 1).
    if (e.ab >= 0) {
      EXPECT_NEAR(d.ab_mix_ms, e.ab, 400.75);
    }
  }
  EXPECT_NEAR(paper()(6.35, 110).ab_mix_ms - 4274, 400.69, 0.06);
}

TEST(FisPaper, NothingIsDosedInsideTheNormalBand) {
  for (double ph = 5.5; ph <= 6.5 + 1e-9; ph += 0.05)
    for (double tds = 1050; tds <= 1400; tds += 10) {
      for (const DosingFis* f : {&paper(), &shipped()}) {
        const Dose d = (*f)(ph, tds);
        EXPECT_EQ(d.ph_up_ms, 0) << ph << "/" << tds;
        EXPECT_EQ(d.ph_down_ms, 0) << ph << "/" << tds;
        EXPECT_EQ(d.ab_mix_ms, 0) << ph << "/" << tds;
        EXPECT_FALSE(d.ph_up_fired || d.ph_down_fired || d.ab_mix_fired);
      }
    }
}

TEST(FisPaper, ThePaperStopsEverythingAbove1400Ppm) {
  const Dose at = paper()(4.54, 1400);
  EXPECT_GT(at.ph_up_ms, 0);  // normal owns x = 1400
  const Dose above = paper()(4.54, 1400.001);
  EXPECT_EQ(above.ph_up_ms, 0);
  EXPECT_FALSE(above.ph_up_fired || above.ph_down_fired || above.ab_mix_fired);
}

// Where the normal-pH rule fires (pH 4..8), the shipped FIS's `off` term.
bool near_band(double ph) { return ph > 4 && ph < 8; }

TEST(FisShipped, IdenticalToThePaperUpTo1400PpmAwayFromTheBand) {
  for (const auto& [ph, tds] : random_readings(5000, 7, 1400)) {
    const Dose a = paper()(ph, tds), b = shipped()(ph, tds);
    EXPECT_EQ(a.ab_mix_ms, b.ab_mix_ms) << ph << "/" << tds;
    if (near_band(ph)) {
      // The `off` term only ever pulls the pH dose towards 0.
      EXPECT_LE(b.ph_up_ms, a.ph_up_ms + 1e-9) << ph << "/" << tds;
      EXPECT_LE(b.ph_down_ms, a.ph_down_ms + 1e-9) << ph << "/" << tds;
      continue;
    }
    EXPECT_EQ(a.ph_up_ms, b.ph_up_ms) << ph << "/" << tds;
    EXPECT_EQ(a.ph_down_ms, b.ph_down_ms) << ph << "/" << tds;
  }
}

TEST(FisShipped, PhDoseFallsContinuouslyToZeroAtTheBandEdge) {
  // issue 8: the paper's pH Up dose grows as pH nears the band (682 ms at 4.5,
  // 898 at 5.49 at 1200 ppm, then 0); the shipped one falls to 0 without a step.
  for (double tds : {110.0, 300.0, 700.0, 1200.0, 1800.0}) {
    SCOPED_TRACE(testing::Message() << "TDS " << tds);
    double up_before = 1e9, down_before = 1e9;
    for (int i = 0; i <= 150; ++i) {
      const double d = 1.5 * (1 - i / 150.0);  // distance to the band: 1.5 .. 0
      const double up = shipped()(5.5 - d - 1e-9, tds).ph_up_ms;
      const double down = shipped()(6.5 + d + 1e-9, tds).ph_down_ms;
      // Flat up to pH 4.75 (608-614 ms: the paper's dose grows by as much
      // as `off` takes away), then falling all the way.
      const double slack = d > 0.75 ? 7.0 : 1e-6;
      EXPECT_LE(up, up_before + slack) << "pH " << 5.5 - d;
      EXPECT_LE(down, down_before + slack) << "pH " << 6.5 + d;
      // Continuous: within 0.01 pH it moves by less than 120 ms (the paper's
      // last step, 897.5 -> 0 ms, is the discontinuity this removes).
      if (i > 0) {
        EXPECT_LT(up_before - up, 120) << "pH " << 5.5 - d;
        EXPECT_LT(down_before - down, 120) << "pH " << 6.5 + d;
      }
      up_before = up, down_before = down;
    }
    EXPECT_LT(shipped()(5.49, tds).ph_up_ms, 50);
    EXPECT_LT(shipped()(6.51, tds).ph_down_ms, 50);
    EXPECT_LT(shipped()(5.499, tds).ph_up_ms, 5);
    EXPECT_GT(paper()(5.49, tds == 1800.0 ? 1400 : tds).ph_up_ms, 800);
  }
  // Symmetric about pH 6, like the paper's terms.
  EXPECT_NEAR(shipped()(5.0, 1200).ph_up_ms, shipped()(7.0, 1200).ph_down_ms, 1e-9);
}

TEST(FisShipped, AbovePpm1400PhCorrectionContinuesAndFertilizerStops) {
  for (const auto& [ph, r] : random_readings(2000, 8)) {
    const double tds = 1400 + r / 2000 * 600 + 1e-9;
    const Dose d = shipped()(ph, tds);
    const Dose at1400 = shipped()(ph, 1400);
    EXPECT_EQ(d.ab_mix_ms, 0);
    EXPECT_FALSE(d.ab_mix_fired);
    EXPECT_EQ(d.ph_up_ms, at1400.ph_up_ms) << ph << "/" << tds;
    EXPECT_EQ(d.ph_down_ms, at1400.ph_down_ms) << ph << "/" << tds;
  }
  EXPECT_NEAR(shipped()(3.5, 1800).ph_up_ms, paper()(3.5, 1200).ph_up_ms, 1e-9);
  EXPECT_GT(shipped()(10.55, 2000).ph_down_ms, 1500);
}

TEST(FisProperties, RandomReadings) {
  for (const DosingFis* f : {&paper(), &shipped()}) {
    for (const auto& [ph, tds] : random_readings(20000, 9)) {
      const Dose d = (*f)(ph, tds);
      SCOPED_TRACE(testing::Message() << "pH " << ph << " TDS " << tds);
      for (double ms : {d.ph_up_ms, d.ph_down_ms}) {
        EXPECT_GE(ms, 0);
        EXPECT_LE(ms, 3000);
      }
      EXPECT_GE(d.ab_mix_ms, 0);
      EXPECT_LE(d.ab_mix_ms, 8000);
      EXPECT_FALSE(d.ph_up_ms > 0 && d.ph_down_ms > 0);
      EXPECT_EQ(d.ph_up_ms > 0, d.ph_up_fired);
      EXPECT_EQ(d.ph_down_ms > 0, d.ph_down_fired);
      EXPECT_EQ(d.ab_mix_ms > 0, d.ab_mix_fired);
    }
  }
}

TEST(FisProperties, NonFiniteReadingsDoseNothing) {
  const double nan = std::nan(""), inf = INFINITY;
  for (auto [ph, tds] : {std::pair{nan, 300.0}, {4.5, nan}, {inf, 300.0}, {4.5, -inf}}) {
    const Dose d = paper()(ph, tds);
    EXPECT_EQ(d.ph_up_ms + d.ph_down_ms + d.ab_mix_ms, 0);
    EXPECT_FALSE(d.ph_up_fired || d.ph_down_fired || d.ab_mix_fired);
  }
}

TEST(FisTerms, StepConventionAndEnds) {
  const Term normal{"normal", {{625, 0}, {1050, 1}, {1400, 1}, {1400, 0}}};
  struct Case {
    double x, mu, right;
  };
  for (const auto& c : std::initializer_list<Case>{{0, 0, 0},
                                                  {625, 0, 0},
                                                  {837.5, 0.5, 0.5},
                                                  {1050, 1, 1},
                                                  {1400, 1, 0},  // the first point owns x
                                                  {1400.0001, 0, 0},
                                                  {5000, 0, 0}}) {
    EXPECT_DOUBLE_EQ(normal.mu(c.x), c.mu) << c.x;
    EXPECT_DOUBLE_EQ(normal.mu_right(c.x), c.right) << c.x;
  }
  const Term up_step{"high", {{1400, 0}, {1400, 1}, {2000, 1}}};
  EXPECT_EQ(up_step.mu(1400), 0);
  EXPECT_EQ(up_step.mu(1400.0001), 1);
  EXPECT_EQ(up_step.mu(9999), 1);   // the last point's mu extends
  const Term shoulder{"s", {{1, 1}, {4, 0}}};
  EXPECT_EQ(shoulder.mu(-5), 1);    // the first point's mu extends
}

// A FIS unlike the paper's: three overlapping output terms, a step inside the
// output universe, OR and NOT; the exact centroid must match brute force.
Fis odd_fis() {
  hydro::fis::Definition def;
  def.inputs = {{"a", "", "a", 0, 10,
                 {{"lo", {{0, 1}, {6, 0}}}, {"hi", {{3, 0}, {10, 1}}}, {"mid", {{2, 0}, {5, 1}, {8, 0}}}}},
                {"b", "", "b", 0, 1, {{"on", {{0, 0}, {1, 1}}}}}};
  def.outputs = {{"y", "", "y", -50, 100,
                  {{"neg", {{-50, 1}, {-10, 1}, {0, 0}}},
                   {"tri", {{-20, 0}, {20, 0.8}, {60, 0}}},
                   {"box", {{30, 0}, {30, 1}, {70, 1}, {70, 0.3}, {100, 0.3}}}}}};
  def.rules = {"IF a IS lo OR b IS NOT on THEN y IS neg", "IF a IS mid AND NOT (b IS on) THEN y IS tri",
               "IF a IS hi THEN y IS box", "if (a is mid or a is hi) and b is on then y is tri"};
  hydro::config::Issues issues;
  auto fis = Fis::build(def, "fis", issues);
  if (!fis) throw std::runtime_error(issues.str());
  return std::move(*fis);
}

TEST(FisCentroid, MatchesBruteForceIntegration) {
  const Fis fis = odd_fis();
  const auto& y = fis.outputs()[0];
  for (const auto& [a10, b] : random_readings(100, 10, 1)) {
    const std::array<double, 2> in{a10 / 14 * 10, b};
    const auto e = fis.explain(in);
    // Brute force straight from the definition: max_t min(clip_t, mu_t(x)).
    const int n = 100000;
    const double dx = (y.max - y.min) / n;
    double area = 0, moment = 0;
    for (int i = 0; i < n; ++i) {
      const double x = y.min + (i + 0.5) * dx;
      double g = 0;
      for (std::size_t t = 0; t < y.terms.size(); ++t)
        g = std::max(g, std::min(e.outputs[0].clip[t], y.terms[t].mu(x)));
      area += g * dx;
      moment += g * x * dx;
    }
    std::array<double, 1> out{};
    std::array<bool, 1> fired{};
    fis.infer(in, out, fired);
    ASSERT_TRUE(fired[0]);
    EXPECT_NEAR(out[0], moment / area, 2e-3) << in[0] << "," << in[1];
    EXPECT_NEAR(e.outputs[0].area, area, 2e-3 * area);
    EXPECT_DOUBLE_EQ(e.outputs[0].centroid, out[0]);
  }
}

TEST(FisExplain, ShowsDegreesStrengthsAndTheAggregate) {
  const Fis& fis = paper().fis();
  const auto e = fis.explain(paper().inputs(4.54, 272));
  const auto ph = *fis.input_index("ph");
  EXPECT_NEAR(e.degrees[ph][1], 0.64, 1e-12);  // weak_acid
  EXPECT_NEAR(e.degrees[ph][2], 0.36, 1e-12);  // normal
  ASSERT_EQ(e.rule_strengths.size(), 14u);
  EXPECT_NEAR(e.rule_strengths[3], 0.64, 1e-12);  // rule 4: weak_acid AND very_low
  EXPECT_EQ(e.rule_strengths[0], 0);
  const auto& up = e.outputs[*fis.output_index("ph_up")];
  EXPECT_TRUE(up.fired);
  const std::vector<Point> expected{{0, 0.64}, {840, 0.64}, {1800, 0}, {3000, 0}};
  ASSERT_EQ(up.aggregate.size(), expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) {
    EXPECT_NEAR(up.aggregate[i].x, expected[i].x, 1e-9);
    EXPECT_NEAR(up.aggregate[i].mu, expected[i].mu, 1e-12);
  }
  EXPECT_NEAR(up.area, 844.8, 1e-9);
  EXPECT_NEAR(up.centroid, 689.0909090909, 1e-6);
  EXPECT_FALSE(e.outputs[*fis.output_index("ph_down")].fired);
  EXPECT_TRUE(e.outputs[*fis.output_index("ph_down")].aggregate.size() <= 4);
}

}  // namespace
