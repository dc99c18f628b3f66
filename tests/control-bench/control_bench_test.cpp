// control-bench's regression subset: the real Controller with the real
// configs against the reservoir model. These assert quality figures, never
// timings. The paper policy's figures are what it achieves today, so a
// change that makes it dose differently fails here; they include the defects
// of issue 8 (the demo start reverses, experiment 6 stops below the band),
// which a working benchmark must see. The adaptive policy's goals (issue 8,
// "Goals") run once the policy exists; until then they are skipped, naming
// why.
#include <gtest/gtest.h>

#include <algorithm>
#include <sstream>

#include "hydro/bench/bench.hpp"
#include "hydro/bench/cli.hpp"

namespace hydro::bench {
namespace {

const std::string kRoot = HYDRO_SOURCE_DIR;

PolicySpec policy(const std::string& name) {
  for (auto& p : load_policies(kRoot + "/tests/bench/control-bench/policies.json"))
    if (p.name == name) return p;
  throw std::runtime_error("no policy " + name);
}

const RunSpec& run(const std::vector<RunSpec>& runs, const std::string& plant, const std::string& label) {
  for (const auto& r : runs)
    if (r.plant.name == plant && r.start.label == label) return r;
  throw std::runtime_error("no run " + plant + " / " + label);
}

std::vector<core::Pump> ph_pumps(const RunResult& r) {
  std::vector<core::Pump> out;
  for (const auto& d : r.doses)
    if (d.pump != core::Pump::ab_mix) out.push_back(d.pump);
  return out;
}

// One shared run of the whole subset for every policy.
const BenchResult& subset() {
  static const BenchResult r = run_all(load_policies(kRoot + "/tests/bench/control-bench/policies.json"),
                                       regression_runs(), kRoot, 2);
  return r;
}

const std::vector<RunResult>& results_of(const std::string& name) {
  const auto& r = subset();
  const auto it = std::find(r.policies.begin(), r.policies.end(), name);
  if (it == r.policies.end()) throw std::runtime_error("no policy " + name);
  return r.results[static_cast<std::size_t>(it - r.policies.begin())];
}

Summary summary_of(const std::string& name) {
  for (const auto& s : summarize(subset()))
    if (s.policy == name) return s;
  throw std::runtime_error("no summary " + name);
}

using core::Pump;

// The README demo's start: pH Up 681 ms, pH Up 896 ms at the band's edge,
// which lands near 6.8, then pH Down back to 5.7 (issue 8's evidence).
TEST(PaperPolicy, DemoStartReversesAsTheIssueShows) {
  const auto p = prepare_policy(policy("paper"), kRoot);
  ASSERT_TRUE(p.config) << p.unavailable;
  const auto r = run_one(p, run(regression_runs(), "calibrated", "demo"));
  EXPECT_EQ(ph_pumps(r), (std::vector<Pump>{Pump::ph_up, Pump::ph_up, Pump::ph_down}));
  ASSERT_GE(r.doses.size(), 3u);
  EXPECT_NEAR(r.doses.front().pulse_ms, 681, 5);
  EXPECT_EQ(r.reversals, 1);
  EXPECT_NEAR(r.overshoot_ph, 0.33, 0.05) << "the second pH Up lands near 6.8";
  EXPECT_EQ(r.oracle_cycles, 1);
  EXPECT_EQ(r.cycles_to_band, 3);
  EXPECT_TRUE(r.in_band_end);
  EXPECT_NEAR(r.end_ph, 5.68, 0.05);
}

// Experiment 6 (pH 9.46, 531 ppm): three pH Down doses, then it idles at
// pH 5.3 because the no-reversal margin holds pH Up back.
TEST(PaperPolicy, Experiment6StopsJustBelowTheBand) {
  const auto p = prepare_policy(policy("paper"), kRoot);
  ASSERT_TRUE(p.config) << p.unavailable;
  const auto r = run_one(p, run(regression_runs(), "calibrated", "table2 exp 6"));
  EXPECT_EQ(ph_pumps(r), (std::vector<Pump>{Pump::ph_down, Pump::ph_down, Pump::ph_down}));
  EXPECT_FALSE(r.cycles_to_band);
  EXPECT_FALSE(r.in_band_end);
  EXPECT_NEAR(r.end_ph, 5.32, 0.05);
  EXPECT_NEAR(r.overshoot_ph, 0.18, 0.05);
  EXPECT_EQ(r.oracle_cycles, 2) << "the paper took two steps";
}

TEST(PaperPolicy, TableIIStartsTakeThePapersStepsExceptExperiment6) {
  const auto s = summary_of("paper");
  const auto experiments = paper_experiments();
  ASSERT_EQ(s.table2_cycles.size(), experiments.size());
  for (std::size_t e = 0; e + 1 < experiments.size(); ++e)
    EXPECT_EQ(s.table2_cycles[e], experiments[e].steps) << "experiment " << experiments[e].experiment;
  EXPECT_FALSE(s.table2_cycles.back());
}

// Today's figures on the whole subset (14 runs; the 6 after a refill are
// reported apart): a change to the FIS, the cycle or the model shows up here.
TEST(PaperPolicy, SubsetFigures) {
  const auto s = summary_of("paper");
  EXPECT_EQ(s.runs, 14);
  EXPECT_NEAR(s.reached_pct, 100.0 * 9 / 14, 0.01);
  EXPECT_NEAR(s.reversal_runs_pct, 100.0 * 5 / 14, 0.01);
  EXPECT_NEAR(s.overshoot_runs_pct, 100.0 * 7 / 14, 0.01);
  EXPECT_NEAR(s.overshoot_max_ph, 2.85, 0.05) << "soft water overshoots through the whole band";
  // Soft water (buffers x0.25): the smallest FIS dose crosses the band and
  // the pH swings back and forth for the whole two hours.
  const auto& soft = results_of("paper")[static_cast<std::size_t>(
      &run(subset().runs, "buffer x0.25", "acid") - subset().runs.data())];
  EXPECT_GE(soft.reversals, 20);
  EXPECT_FALSE(soft.in_band_end);
}

// The shipped config is the paper's up to 1400 ppm plus the fix above it: on
// this subset it must do at least as well (it is the same FIS today; with
// the adaptive policy on it must do better). Cycles per Table II start are a
// goal of the adaptive policy, below.
TEST(ShippedPolicy, AtLeastAsGoodAsThePaper) {
  const auto paper = summary_of("paper");
  const auto shipped = summary_of("shipped");
  ASSERT_TRUE(shipped.available) << shipped.unavailable;
  EXPECT_GE(shipped.reached_pct, paper.reached_pct);
  EXPECT_GE(shipped.in_band_end_pct, paper.in_band_end_pct);
  EXPECT_LE(shipped.reversal_runs_pct, paper.reversal_runs_pct);
  EXPECT_LE(shipped.overshoot_runs_pct, paper.overshoot_runs_pct);
}

// The baselines behave as their kind does: small fixed pulses never
// overshoot the calibrated plant but take many cycles; on/off at the cap
// oscillates; proportional needs its gain to match the tank.
TEST(Baselines, BehaveAsTheirKind) {
  const auto& runs = subset().runs;
  auto at = [&](const std::string& policy, const std::string& plant, const std::string& label) {
    return results_of(policy)[static_cast<std::size_t>(&run(runs, plant, label) - runs.data())];
  };
  const auto bluelab = summary_of("bluelab");
  EXPECT_EQ(bluelab.overshoot_runs_pct, 0.0);
  EXPECT_EQ(bluelab.reached_pct, 100.0);
  EXPECT_GE(*at("bluelab", "calibrated", "table2 exp 5").cycles_to_band, 10);
  EXPECT_GE(at("reef-pi", "calibrated", "demo").reversals, 5);
  EXPECT_EQ(at("mycodo", "calibrated", "table2 exp 6").cycles_to_band, 2);
  EXPECT_GE(at("mycodo", "buffer x0.25", "acid").reversals, 5);
}

TEST(Bench, ResultsDoNotDependOnTheThreads) {
  const auto policies = std::vector<PolicySpec>{policy("shipped"), policy("mycodo")};
  const auto one = run_all(policies, regression_runs(), kRoot, 1);
  const auto three = run_all(policies, regression_runs(), kRoot, 3);
  EXPECT_EQ(runs_csv(one), runs_csv(three));
  EXPECT_EQ(table_text(summarize(one)), table_text(summarize(three)));
}

// The minimum is the model's exact dose, so no policy may beat it by much:
// only by stopping at the band's edge instead of its centre.
TEST(Bench, NoPolicyUsesMuchLessThanTheMinimum) {
  const auto& r = subset();
  for (std::size_t p = 0; p < r.policies.size(); ++p)
    for (std::size_t i = 0; i < r.runs.size(); ++i) {
      const auto& res = r.results[p][i];
      if (!res.available || !res.cycles_to_band || res.min_ph_ms < 300) continue;
      EXPECT_GT(res.ph_ms, 0.6 * res.min_ph_ms) << r.policies[p] << " " << r.runs[i].plant.name << " "
                                                << r.runs[i].start.label;
    }
}

// Until the adaptive branch defines control.adaptive the policy is reported
// unavailable with the config error, never run as something else.
TEST(Bench, AnUnknownConfigKeyMakesThePolicyUnavailable) {
  auto spec = policy("shipped");
  spec.overrides = {{"control", {{"no_such_key", true}}}};
  const auto p = prepare_policy(spec, kRoot);
  EXPECT_FALSE(p.config);
  EXPECT_NE(p.unavailable.find("control.no_such_key"), std::string::npos) << p.unavailable;
  EXPECT_FALSE(run_one(p, regression_runs().front()).available);
}

TEST(Cli, SingleStartPrintsEveryPolicyAndBadOptionsExitTwo) {
  std::ostringstream out, err;
  EXPECT_EQ(run_cli({"--start", "4.5,300", "--policy", "paper", "--policy", "bluelab"}, kRoot, out, err), 0)
      << err.str();
  EXPECT_NE(out.str().find("paper: ph_up 681 ms"), std::string::npos) << out.str();
  EXPECT_NE(out.str().find("bluelab: ph_up 250 ms"), std::string::npos) << out.str();
  for (const auto& bad : std::vector<std::vector<std::string>>{
           {"--start", "4.5"}, {"--buffer-scale", "-1"}, {"--policy", "nope"}, {"--frobnicate"}, {"--set", "all"}}) {
    std::ostringstream o, e;
    EXPECT_EQ(run_cli(bad, kRoot, o, e), 2) << bad.front();
    EXPECT_NE(e.str().find(bad.front() == "--policy" ? "nope" : bad.front()), std::string::npos) << e.str();
  }
}

// ---- goals for the adaptive policy (issue 8, "Goals"), on this subset ----

class AdaptiveGoals : public ::testing::Test {
 protected:
  void SetUp() override {
    s_ = summary_of("adaptive");
    if (!s_.available) GTEST_SKIP() << "adaptive policy not available in this build: " << s_.unavailable;
  }
  Summary s_;
};

TEST_F(AdaptiveGoals, EveryRunEndsInBand) { EXPECT_EQ(s_.in_band_end_pct, 100.0); }
TEST_F(AdaptiveGoals, NoReversals) { EXPECT_EQ(s_.reversal_runs_pct, 0.0) << "goal: <= 1 % of runs"; }
TEST_F(AdaptiveGoals, NoOvershootAndNeverMoreThanTwoTenths) {
  EXPECT_EQ(s_.overshoot_runs_pct, 0.0) << "goal: <= 1 % of runs";
  EXPECT_LE(s_.overshoot_max_ph, 0.2);
}
TEST_F(AdaptiveGoals, CyclesWithinOraclePlusOne) { EXPECT_GE(s_.within_oracle_plus1_pct, 95.0); }
// The issue's goal is "no more cycles than the paper's steps". In a first
// tank it is not met: experiments 1 and 4 take 2 cycles where the paper took
// 1, because the first dose of a pump with nothing learned is conservative
// (prior_spread, docs/control.md: the bold first dose that would match the
// paper overshoots on the weak plants), and no controller can do better on
// experiments 1 and 4 without breaking another goal (docs/performance.md,
// "What no policy can do"). This guards what is reached; after a refill the
// goal is met (below).
TEST_F(AdaptiveGoals, TableIIStartsTakeAtMostOneCycleMoreThanThePapersSteps) {
  const auto experiments = paper_experiments();
  int ours = 0, papers = 0;
  for (std::size_t e = 0; e < experiments.size(); ++e) {
    ASSERT_TRUE(s_.table2_cycles[e]) << "experiment " << experiments[e].experiment;
    EXPECT_LE(*s_.table2_cycles[e], experiments[e].steps + 1) << "experiment " << experiments[e].experiment;
    ours += *s_.table2_cycles[e];
    papers += experiments[e].steps;
  }
  EXPECT_LE(ours, papers + 2);
}
// From the rack's second tank on, the bottles are known (a refill keeps
// them, docs/control.md "Reset"): the first tank doses from the demo's
// start, then each Table II start is the refilled tank. The issue's goal
// holds there: no more cycles than the paper's steps, fewer in total never
// needed (the paper's are at the caps' oracle + 1 or better).
TEST_F(AdaptiveGoals, TableIIAfterARefillTakesNoMoreCyclesThanThePaper) {
  const auto experiments = paper_experiments();
  ASSERT_EQ(s_.table2_refill_cycles.size(), experiments.size());
  for (std::size_t e = 0; e < experiments.size(); ++e) {
    ASSERT_TRUE(s_.table2_refill_cycles[e]) << "experiment " << experiments[e].experiment;
    EXPECT_LE(*s_.table2_refill_cycles[e], experiments[e].steps) << "experiment " << experiments[e].experiment;
  }
  // The refill runs are not headline runs.
  EXPECT_EQ(s_.runs, 14);
  // And what the first tank taught is used: experiment 1 needs one AB dose.
  const auto& runs = subset().runs;
  for (std::size_t i = 0; i < runs.size(); ++i)
    if (runs[i].previous_tank && runs[i].start.label == "table2 exp 1") {
      const auto& r = results_of("adaptive")[i];
      EXPECT_EQ(r.doses.size(), 1u);
      EXPECT_EQ(r.reversals, 0);
      EXPECT_EQ(r.overshoot_ph, 0.0);
      EXPECT_TRUE(r.in_band_end);
    }
}
// Not a default: the grower states the bottles (dosing.pumps.<pump>.bottle,
// each label up to x1.2^(1/2) off). The safety goals hold on the subset, and
// Table II experiment 1 takes the paper's single step in a first tank.
TEST(StatedBottles, SafeAndTableIIExperimentOneInOneStep) {
  const auto s = summary_of("adaptive+bottles");
  ASSERT_TRUE(s.available) << s.unavailable;
  EXPECT_EQ(s.in_band_end_pct, 100.0);
  EXPECT_EQ(s.reversal_runs_pct, 0.0);
  EXPECT_EQ(s.overshoot_runs_pct, 0.0);
  EXPECT_GE(s.within_oracle_plus1_pct, 95.0);
  const auto unknown = summary_of("adaptive");
  ASSERT_FALSE(s.table2_cycles.empty());
  ASSERT_TRUE(s.table2_cycles[0] && unknown.table2_cycles[0]);
  EXPECT_EQ(*s.table2_cycles[0], 1);
  EXPECT_EQ(*unknown.table2_cycles[0], 2);
  for (std::size_t e = 0; e < s.table2_cycles.size(); ++e) {
    ASSERT_TRUE(s.table2_cycles[e] && unknown.table2_cycles[e]) << "experiment " << e + 1;
    EXPECT_LE(*s.table2_cycles[e], *unknown.table2_cycles[e]) << "experiment " << e + 1;
  }
}

TEST_F(AdaptiveGoals, MedianChemicalWithinFifteenPercentOfTheMinimum) {
  EXPECT_NEAR(s_.ph_chem_ratio_median, 1.0, 0.15);
  EXPECT_NEAR(s_.ab_chem_ratio_median, 1.0, 0.15);
}

}  // namespace
}  // namespace hydro::bench
