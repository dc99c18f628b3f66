// Differential test against fuzzylite, the reference Mamdani library, running
// the same FIS (written as FLL from our parsed config). At centroid
// resolution 10000 its sampling error is far below 0.01 ms, so any larger
// gap is a bug in one of the two.
#include <gtest/gtest.h>

#include <cmath>

#include "fuzzylite_reference.hpp"
#include "support.hpp"

namespace {

using hydro::fis::DosingFis;
using hydro::fis::testing::Fuzzylite;

void expect_agreement(const DosingFis& fis, std::uint64_t seed, std::size_t points, double tolerance_ms = 0.01) {
  Fuzzylite fl(fis.fis(), 10000);
  // Where an aggregate ends in a sliver (a rule fires with strength ~0.001),
  // fuzzylite's own sampling error at 10000 can exceed 0.01 ms; there a
  // resolution of 10^6 must agree with us to 0.001 ms instead.
  Fuzzylite fine(fis.fis(), 1000000);
  double max_diff = 0;
  std::size_t no_rule = 0, refined = 0;
  for (const auto& [ph, tds] : hydro::fis::testing::random_readings(points, seed)) {
    const auto in = fis.inputs(ph, tds);
    std::array<double, 3> ours{}, ref{}, ref_fine{};
    std::array<bool, 3> fired{};
    fis.fis().infer(in, ours, fired);
    fl.infer(in, ref);
    for (std::size_t o = 0; o < 3; ++o) {
      // fuzzylite gives NaN where no rule fires; that is our 0 (pump off).
      EXPECT_EQ(std::isnan(ref[o]), !fired[o]) << "pH " << ph << " TDS " << tds << " output " << o;
      no_rule += std::isnan(ref[o]) ? 1u : 0u;
      const double diff = std::abs(ours[o] - (std::isnan(ref[o]) ? 0.0 : ref[o]));
      max_diff = std::max(max_diff, diff);
      if (diff <= tolerance_ms) continue;
      ++refined;
      fine.infer(in, ref_fine);
      ASSERT_LE(std::abs(ours[o] - ref_fine[o]), 0.001)
          << "pH " << ph << " TDS " << tds << " output " << o << ": ours " << ours[o]
          << " fuzzylite@10000 " << ref[o] << " fuzzylite@10^6 " << ref_fine[o];
    }
  }
  EXPECT_GT(no_rule, 0u);           // the sample covers the pump-off regions too
  EXPECT_LE(refined, points / 200);  // slivers are rare; anything more is a real disagreement
  std::printf("%zu points: max |ours - fuzzylite@10000| = %.6f ms; %zu outputs above %.2f ms "
              "agreed with fuzzylite@10^6 within 0.001 ms\n",
              points, max_diff, refined, tolerance_ms);
}

TEST(FisVsFuzzylite, PaperConfigAtResolution10000) {
  expect_agreement(hydro::fis::testing::paper(), 11, 10000);
}

// The shipped config uses OR and parentheses in rules. Its pH outputs start
// at -300 ms (the `off` term), so `fast` steps from 0 to 1 at 0 inside the
// universe, where fuzzylite's sampling at 10000 errs by up to ~0.02 ms on
// almost every reading (0.014 at most before the step): 0.05 ms there, and
// the 10^6 check below it stays 0.001 ms.
TEST(FisVsFuzzylite, ShippedConfigAtResolution10000) {
  expect_agreement(hydro::fis::testing::shipped(), 12, 10000, 0.05);
}

TEST(FisVsFuzzylite, FllIsWhatWeThinkItIs) {
  const std::string fll = hydro::fis::testing::to_fll(hydro::fis::testing::paper().fis(), 10000);
  EXPECT_NE(fll.find("  term: normal Discrete 625 0 1050 1 1400 1 1400 0\n"), std::string::npos) << fll;
  EXPECT_NE(fll.find("  rule: if ph is weak_acid and tds is low then ph_up is fast and ab_mix is fast\n"),
            std::string::npos);
  EXPECT_NE(fll.find("defuzzifier: Centroid 10000"), std::string::npos);
}

}  // namespace
