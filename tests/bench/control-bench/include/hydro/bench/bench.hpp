#pragma once
// control-bench: closed-loop control quality on a virtual clock. The real
// hydro::core Controller, configured from real config files and driven by the
// real FIS (or a baseline dose rule), doses the real reservoir model
// (hydro::sim_plant, mega-sim's plant without simavr) through readings taken
// the way the firmware takes them. No simavr, no sockets, no wall clock:
// every run is a pure function of its plant, its start and its policy.
// docs/performance.md shows the figures; tests/bench/control-bench/README.md how.
#include <array>
#include <limits>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hydro/bench/loop.hpp"
#include "hydro/config/hydrod.hpp"
#include "hydro/core/controller.hpp"

namespace hydro::bench {

// The ranges of reservoirs (issue 8): the random plants are drawn
// from them, and the bound below holds over them.
struct PlantRanges {
  double buffer_min = 0.25, buffer_max = 4.0;  // x the fitted buffer totals
  double bottle_min = 0.5, bottle_max = 2.0;   // x the fitted pH Up, pH Down and AB bottles
};
// Issue 8's limit on overshoot: never more than this past the band's far edge.
inline constexpr double kOvershootGoalPh = 0.2;

// The default set (>= 2000 runs): the calibrated plant and one variation at a
// time over a grid of starts and the six Table II starts, plus seeded random
// plants from random starts. Deterministic for a given seed.
std::vector<RunSpec> default_runs(std::uint64_t seed = 1);
// The regression subset ctest runs (14 runs): the calibrated plant from the
// Table II starts and the README demo's start (pH 4.5, 300 ppm), a soft and
// a hard water from acid and alkaline starts, a 10 L tank and a strong pH Up
// from the demo start, slow mixing from experiment 6's start. Both sets end
// with the six Table II starts after a refill (previous_tank: first_tank()).
std::vector<RunSpec> regression_runs();
// Table II's experiments: first row's start and the number of steps the paper took.
struct PaperExperiment {
  int experiment;
  StartSpec start;
  int steps;
};
std::vector<PaperExperiment> paper_experiments();
// The tank before the refill in the "Table II after a refill" runs: the
// README demo's start (pH 4.5, 300 ppm), not one of Table II's.
StartSpec first_tank();

// ---- policies ----

// A dose rule replacing the FIS for the baselines. It sees what the FIS sees
// (the settled pH and TDS at a decision) and answers in ms; the Controller
// keeps every cap, lockout, band gate and the no-reversal rule above it.
class DoseRule {
 public:
  virtual ~DoseRule() = default;
  virtual core::FisOutput dose(double ph, double tds_ppm) = 0;
};

struct PolicySpec {
  std::string name;
  std::string description;
  std::string config;        // config file, relative to the source root
  nlohmann::json overrides;  // JSON merge patch on that file (e.g. {"control":{"adaptive":true}})
  nlohmann::json rule;       // null: the config's FIS; else a baseline rule {"kind": ...}
  // "bottles_stated": {"spread": S}: the grower states every dosing bottle's
  // strength (dosing.pumps.<pump>.bottle) as a label would, wrong by up to
  // S^(1/2) (seeded per plant), with spread S. nullopt: the bottles are unknown.
  std::optional<double> bottles_stated_spread;
};
// The bottles a grower would state for this plant (bottles_stated_spread).
std::array<std::optional<core::KnownBottle>, core::kPumpCount> stated_bottles(
    const PlantSpec& plant, double spread);
// Reads the policy list (tests/bench/control-bench/policies.json). Throws
// std::runtime_error naming the bad entry.
std::vector<PolicySpec> load_policies(const std::string& file);

// A policy ready to run: its parsed config, or why it cannot run.
struct Policy {
  PolicySpec spec;
  std::optional<app::HydrodConfig> config;  // nullopt: unavailable
  std::string unavailable;                  // the config errors, when unavailable
  // A fresh rule per run (rules may keep state between decisions).
  [[nodiscard]] core::FisFunction dose_function() const;
};
// Parses the policy's config (file + overrides + the plant's level targets
// for volume_l). Never throws for a config error: the policy is then
// unavailable, with the errors (e.g. "control.adaptive: unknown key").
Policy prepare_policy(const PolicySpec& spec, const std::string& source_root, double volume_l = 20.0);

// ---- one run (the loop itself: hydro/bench/loop.hpp) ----

// Runs one plant from one start under one policy. Deterministic.
RunResult run_one(const Policy& policy, const RunSpec& run, const RunOptions& options = {});

// ---- many runs ----

struct BenchResult {
  std::vector<std::string> policies;
  std::vector<std::string> unavailable;  // per policy: empty, or why
  std::vector<RunSpec> runs;
  std::vector<std::vector<RunResult>> results;  // [policy][run]
};
// Every policy on every run, on `threads` threads (results do not depend on it).
BenchResult run_all(const std::vector<PolicySpec>& policies, const std::vector<RunSpec>& runs,
                    const std::string& source_root, int threads, const RunOptions& options = {});

// Per policy, over its runs.
struct Summary {
  std::string policy;
  bool available = true;
  std::string unavailable;
  int runs = 0;
  double reached_pct = 0, in_band_end_pct = 0;
  double cycles_median = 0, cycles_p90 = 0;
  int cycles_max = 0;
  double within_oracle_plus1_pct = 0;  // of all runs: reached band within oracle + 1 cycles
  double reversal_runs_pct = 0;
  double overshoot_runs_pct = 0;       // runs with any excursion past the far edge
  double overshoot_max_ph = 0;
  double ph_chem_ratio_median = 0;     // used / minimum, runs with a pH minimum
  double ab_chem_ratio_median = 0;
  std::vector<std::optional<int>> table2_cycles;  // per paper experiment, calibrated plant
  std::vector<std::optional<int>> table2_refill_cycles;  // the same, after a refill (previous_tank)
};
std::vector<Summary> summarize(const BenchResult& r);

// ---- what no policy can do (bound.cpp) ----

// True when no controller that learns from settled readings can bring this
// run's pH into the band in fewer than three pH doses without taking some
// plant of `ranges` more than `overshoot_ph` past the band's far edge: after
// any first dose that is safe on every such plant, a softer plant with a
// weaker bottle reads the same, and the second dose this plant needs would
// overshoot it.
bool needs_three_ph_doses(const PlantSpec& plant, const StartSpec& start, const core::Band& band,
                          double overshoot_ph = kOvershootGoalPh, const PlantRanges& ranges = {});
// The most `cycles <= oracle+1` any such controller can reach on these runs
// (headline runs only): a run with oracle 1 that needs three pH doses is
// beyond oracle + 1 for every one of them.
struct OracleBound {
  int runs = 0;
  int beyond = 0;  // runs no such controller brings in within oracle + 1
  double pct = 100.0;
};
OracleBound oracle_plus1_bound(const BenchResult& r, const core::Band& band = {});

std::string table_text(const std::vector<Summary>& s);
std::string table_csv(const std::vector<Summary>& s);
std::string runs_csv(const BenchResult& r);  // one row per policy and run
// Per plant (random plants as one group) and policy: "% in band at 2 h / % with a reversal".
std::string table_by_plant(const BenchResult& r);
std::string svg(const BenchResult& r, const std::vector<Summary>& s);

// ---- whole grows (control-bench --grow, grow.cpp) ----

// The default grow set: lettuce- and tomato-like water use, nitrate and
// ammonium drift, supply water of 0-4 meq/L, buffers x0.25-x4, an ageing
// probe, a bottle that runs dry and a mid-crop refill, each `days` long,
// from pH 6.0 and 1200 ppm in 20 L. The first is the one plotted.
std::vector<RunSpec> default_grows(double days = 30);
// What ctest runs (3 grows of a grown crop; run them for 3 days).
std::vector<RunSpec> regression_grows();

// Per policy, over its grows (time weighted on the bulk, docs/performance.md).
struct GrowSummary {
  std::string policy;
  bool available = true;
  std::string unavailable;
  int grows = 0;
  double ph_in_band_pct = 0, tds_in_band_pct = 0;  // TDS where reachable (not above the band's top)
  double ph_sd = 0;                                // about the band centre
  double worst_excursion_ph = 0;                   // past either edge, worst grow
  int reversals = 0;                               // all grows
  double ph_doses_per_day = 0;                     // median over grows
  double chemical_ratio = 0;                       // pH chemical / the model's minimum, median over grows
  int dry_bottles = 0;                             // times a bottle ran dry, all grows
  double bottle_alarm_latency_h = std::numeric_limits<double>::quiet_NaN();            // worst; infinity: no alarm; NaN: no bottle ran dry
  int false_alarms = 0;                            // all grows
  int level_high_alarms = 0;                       // the policy overfilled the tank (true alarms), all grows
};
std::vector<GrowSummary> summarize_grows(const BenchResult& r);
std::string grow_table_text(const std::vector<GrowSummary>& s);
std::string grow_table_csv(const std::vector<GrowSummary>& s);
// Per grow and policy: "% pH in band / worst excursion / pH doses a day",
// then the codes of any false alarm.
std::string grow_by_run(const BenchResult& r);
// pH and TDS of one grow over its days, the band shaded.
std::string grow_svg(const BenchResult& r, std::size_t policy, std::size_t run, const core::Band& band);

}  // namespace hydro::bench
