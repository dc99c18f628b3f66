// The plants and starts the benchmark runs: the calibrated Table II
// reservoir, one variation at a time, and seeded random ones.
#include <cmath>
#include <random>
#include <string>

#include "hydro/bench/bench.hpp"
#include "hydro/reservoir/table2.hpp"

namespace hydro::bench {

namespace {

std::string fmt(double v) {
  std::string s = std::to_string(v);
  s.erase(s.find_last_not_of('0') + 1);
  if (!s.empty() && s.back() == '.') s.pop_back();
  return s;
}

PlantSpec calibrated() {
  PlantSpec p;
  p.name = "calibrated";
  return p;
}

// The calibrated plant and each variation of the ranges on its own,
// so a weakness can be traced to one cause.
std::vector<PlantSpec> one_at_a_time() {
  std::vector<PlantSpec> out = {calibrated()};
  auto vary = [&](const std::string& name, auto&& change) {
    PlantSpec p = calibrated();
    p.name = name;
    change(p);
    out.push_back(p);
  };
  for (double x : {0.25, 0.5, 2.0, 4.0}) vary("buffer x" + fmt(x), [x](PlantSpec& p) { p.strengths.buffer_scale = x; });
  for (double x : {0.5, 2.0}) vary("ph_up x" + fmt(x), [x](PlantSpec& p) { p.strengths.ph_up_strength = x; });
  for (double x : {0.5, 2.0}) vary("ph_down x" + fmt(x), [x](PlantSpec& p) { p.strengths.ph_down_strength = x; });
  for (double x : {0.5, 2.0}) vary("ab x" + fmt(x), [x](PlantSpec& p) { p.strengths.ab_strength = x; });
  for (double v : {10.0, 15.0, 25.0}) vary(fmt(v) + " L", [v](PlantSpec& p) { p.volume_l = v; });
  for (double t : {5.0, 30.0, 60.0}) vary("mix tau " + fmt(t) + " s", [t](PlantSpec& p) { p.mix_tau_s = t; });
  for (double n : {6.0, 10.0})
    vary("noise " + fmt(n) + " mV", [n](PlantSpec& p) {
      p.noise_mv = n;
      p.noise_echo_us = 4.0 * n;  // 58 us is a centimetre of water
    });
  for (double o : {-0.1, 0.1}) vary("offset " + fmt(o) + " pH", [o](PlantSpec& p) { p.ph_offset = o; });
  return out;
}

std::vector<StartSpec> table2_starts() {
  std::vector<StartSpec> out;
  for (const auto& e : paper_experiments()) out.push_back(e.start);
  return out;
}

}  // namespace

std::vector<PaperExperiment> paper_experiments() {
  std::vector<PaperExperiment> out;
  for (const auto& step : reservoir::kTable2) {
    if (step.step == 1)
      out.push_back({step.experiment,
                     {step.ph_before, step.tds_before_ppm, "table2 exp " + std::to_string(step.experiment)},
                     0});
    ++out.back().steps;
  }
  return out;
}

StartSpec first_tank() { return {4.5, 300.0, "demo"}; }

namespace {

// Table II's starts on the calibrated plant as the second tank of the rack.
void add_refill_runs(std::vector<RunSpec>& runs, std::uint64_t& seed) {
  for (const auto& s : table2_starts()) {
    runs.push_back({calibrated(), s, seed++, first_tank()});
  }
}

}  // namespace

std::vector<RunSpec> default_runs(std::uint64_t seed) {
  std::vector<RunSpec> runs;
  std::mt19937_64 rng(seed);
  auto next_seed = [&] { return rng(); };
  // pH 3-11 x TDS 100-1800 on a grid, and Table II's starts.
  std::vector<StartSpec> grid;
  for (int ph = 3; ph <= 11; ++ph)
    for (double tds : {100.0, 400.0, 700.0, 1000.0, 1300.0, 1800.0}) grid.push_back({double(ph), tds, "grid"});
  for (const auto& s : table2_starts()) grid.push_back(s);
  for (const auto& plant : one_at_a_time())
    for (const auto& start : grid) runs.push_back({plant, start, next_seed(), std::nullopt});

  // Random plants: every factor drawn at once, log-uniform for the ratios.
  auto uniform = [&](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); };
  auto log_uniform = [&](double lo, double hi) { return std::exp(uniform(std::log(lo), std::log(hi))); };
  const PlantRanges ranges;
  for (int i = 0; i < 40; ++i) {
    PlantSpec p;
    p.name = "random " + std::to_string(i + 1);
    p.strengths = {log_uniform(ranges.buffer_min, ranges.buffer_max),
                   log_uniform(ranges.bottle_min, ranges.bottle_max),
                   log_uniform(ranges.bottle_min, ranges.bottle_max),
                   log_uniform(ranges.bottle_min, ranges.bottle_max)};
    p.volume_l = uniform(10.0, 25.0);
    p.mix_tau_s = uniform(5.0, 60.0);
    p.noise_mv = uniform(3.0, 10.0);
    p.noise_echo_us = 4.0 * p.noise_mv;
    p.ph_offset = uniform(-0.1, 0.1);
    for (int k = 0; k < 20; ++k) {
      const StartSpec start{uniform(3.0, 11.0), uniform(100.0, 1800.0), "random"};
      runs.push_back({p, start, next_seed(), std::nullopt});
    }
  }
  std::uint64_t refill_seed = next_seed();
  add_refill_runs(runs, refill_seed);
  return runs;
}

std::vector<RunSpec> regression_runs() {
  std::vector<RunSpec> runs;
  std::uint64_t seed = 1;
  for (const auto& s : table2_starts()) runs.push_back({calibrated(), s, seed++, std::nullopt});
  runs.push_back({calibrated(), {4.5, 300.0, "demo"}, seed++, std::nullopt});
  for (const auto& p : one_at_a_time()) {
    if (p.name == "buffer x0.25" || p.name == "buffer x4") {
      runs.push_back({p, {3.5, 300.0, "acid"}, seed++, std::nullopt});
      runs.push_back({p, {10.0, 600.0, "alkaline"}, seed++, std::nullopt});
    }
    if (p.name == "10 L" || p.name == "ph_up x2") runs.push_back({p, {4.5, 300.0, "demo"}, seed++, std::nullopt});
    if (p.name == "mix tau 60 s") runs.push_back({p, table2_starts().back(), seed++, std::nullopt});
  }
  add_refill_runs(runs, seed);
  return runs;
}

}  // namespace hydro::bench
