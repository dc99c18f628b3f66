// control-bench --grow's regression subset: three days of a grown crop (a
// strong nitrate drift on hard water, an ammonium drift on a soft buffer,
// and a pH Down bottle that runs dry), every policy. These assert quality
// figures the shipped policy reaches today (docs/performance.md, "A whole
// grow"), so a change that makes it hold the band worse fails here. The
// goals of issue 21 section 3 are judged on the 30-day set (control-bench
// --grow); three days are what a test can afford.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "hydro/bench/bench.hpp"
#include "hydro/bench/cli.hpp"

namespace hydro::bench {
namespace {

const std::string kRoot = HYDRO_SOURCE_DIR;
constexpr double kDays = 3.0;

const BenchResult& grows() {
  static const BenchResult r = [] {
    RunOptions o;
    o.duration_s = kDays * 86'400.0;
    std::vector<PolicySpec> policies;
    for (auto& p : load_policies(kRoot + "/tests/bench/control-bench/policies.json"))
      if (p.name == "shipped" || p.name == "paper" || p.name == "mycodo-pid") policies.push_back(p);
    return run_all(policies, regression_grows(), kRoot, 2, o);
  }();
  return r;
}

GrowSummary summary_of(const std::string& name) {
  for (const auto& s : summarize_grows(grows()))
    if (s.policy == name) return s;
  throw std::runtime_error("no summary " + name);
}

const GrowResult& grow_of(const std::string& policy, std::size_t run) {
  const auto& r = grows();
  const auto it = std::find(r.policies.begin(), r.policies.end(), policy);
  if (it == r.policies.end()) throw std::runtime_error("no policy " + policy);
  const auto& res = r.results[static_cast<std::size_t>(it - r.policies.begin())].at(run);
  if (!res.grow) throw std::runtime_error("no grow result");
  return *res.grow;
}

TEST(GrowBench, FiguresAreSane) {
  for (const auto& s : summarize_grows(grows())) {
    SCOPED_TRACE(s.policy);
    ASSERT_TRUE(s.available) << s.unavailable;
    EXPECT_EQ(s.grows, 3);
    EXPECT_GE(s.ph_in_band_pct, 0.0);
    EXPECT_LE(s.ph_in_band_pct, 100.0);
    EXPECT_GE(s.ph_sd, 0.0);
    EXPECT_GE(s.worst_excursion_ph, 0.0);
    EXPECT_GE(s.dry_bottles, 1) << "the 30 mL pH Down bottle runs dry";
    for (std::size_t i = 0; i < 3; ++i) {
      const auto& g = grow_of(s.policy, i);
      EXPECT_NEAR(g.days, kDays, 1e-6);
      EXPECT_NEAR(g.judged_s, kDays * 86'400.0, 4.0);
      EXPECT_GT(g.trace.size(), 400u) << "a point every 10 min";
    }
  }
}

TEST(GrowBench, TheModelsMinimumFollowsTheDrift) {
  // Nitrate on hard water: base to neutralise, pH Down only; ammonium:
  // acid, pH Up only. 12 mmol/day plus 4 meq/L of the top-ups (2.2 L/day
  // drunk, 0.24 L/day evaporated; the level control refills up to a litre
  // late) is ~21.8 mmol/day: 3 days of 0.995 M acid at 55.6 mL/s ~ 1.18 s.
  const auto& nitrate = grow_of("shipped", 0);
  EXPECT_EQ(nitrate.min_ph_up_ms, 0.0);
  EXPECT_NEAR(nitrate.min_ph_down_ms, 3 * (12 + 4 * (2.2 + 0.24)) / 0.995 / 55.56 * 1000, 150);
  const auto& ammonium = grow_of("shipped", 1);
  EXPECT_EQ(ammonium.min_ph_down_ms, 0.0);
  EXPECT_GT(ammonium.min_ph_up_ms, 0.0);
}

// Today (2026-12-22, with the drift-aware controller of issue 21 section
// 3): pH in band 100 %, TDS 99.82 %, SD 0.154, worst excursion 0, 0
// reversals, 3.7 pH doses a day, chemical 1.40 x the minimum, bottle dry ->
// alarm 8.6 h at worst, 0 false alarms. Three days of a grown crop start
// with a day in which pH is left to the band (the drift is not yet told
// from the daily wave), and holding the centre after it costs chemical a
// 30-day grow does not show (1.09 x there, docs/performance.md).
TEST(GrowBench, ShippedPolicyHoldsWhatItHoldsToday) {
  const auto s = summary_of("shipped");
  EXPECT_GE(s.ph_in_band_pct, 99.5);
  EXPECT_GE(s.tds_in_band_pct, 99.5);
  EXPECT_LE(s.ph_sd, 0.18);
  EXPECT_LE(s.worst_excursion_ph, 0.05);
  EXPECT_EQ(s.reversals, 0);
  EXPECT_LE(s.ph_doses_per_day, 6.0);
  EXPECT_LE(s.chemical_ratio, 1.5);
  EXPECT_GE(s.chemical_ratio, 0.9) << "no policy can hold the band on much less than the drift it neutralises";
  EXPECT_LE(s.bottle_alarm_latency_h, 12.0);
  EXPECT_EQ(s.false_alarms, 0);
}

// The baselines are worse than the shipped policy where the issue says a
// grower suffers: the paper's FIS reverses, the PID overshoots on a soft buffer.
TEST(GrowBench, BaselinesShowTheirKnownWeaknesses) {
  EXPECT_GT(summary_of("paper").reversals, 10);
  EXPECT_GT(summary_of("mycodo-pid").worst_excursion_ph, 1.0);
  EXPECT_LT(summary_of("paper").ph_in_band_pct, summary_of("shipped").ph_in_band_pct);
}

TEST(GrowBench, CsvHasOneRowPerPolicyAndBadOptionsExitTwo) {
  std::ostringstream out, err;
  EXPECT_EQ(run_cli({"--grow", "--set", "regression", "--days", "0.05", "--policy", "shipped", "--csv"}, kRoot, out,
                    err),
            0)
      << err.str();
  const std::string text = out.str();
  EXPECT_EQ(text.substr(0, text.find('\n')),
            "policy,grows,ph_in_band_pct,tds_in_band_pct,ph_sd,worst_excursion_ph,reversals,ph_doses_per_day,"
            "chemical_ratio,bottle_alarm_latency_h,false_alarms,level_high_alarms");
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 2);
  std::ostringstream o2, e2;
  EXPECT_EQ(run_cli({"--grow", "--days", "0"}, kRoot, o2, e2), 2);
  EXPECT_NE(e2.str().find("--days"), std::string::npos) << e2.str();
  EXPECT_EQ(run_cli({"--days", "3"}, kRoot, o2, e2), 2) << "--days without --grow";
}

}  // namespace
}  // namespace hydro::bench
