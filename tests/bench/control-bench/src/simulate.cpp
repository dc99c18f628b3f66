// Many runs: every policy on every run, on a pool of threads, each run by
// the closed loop of hydro::bench_loop (loop/src/loop.cpp).
#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <random>
#include <thread>

#include "hydro/bench/bench.hpp"
#include "hydro/common/config_reader.hpp"
#include "hydro/reservoir/reservoir.hpp"

namespace hydro::bench {

namespace {

// The config a policy runs with (file + overrides) and its rule, compared.
bool same_policy(const PolicySpec& a, const PolicySpec& b, const std::string& root) {
  auto merged = [&root](const PolicySpec& p) {
    nlohmann::json j;
    try {
      j = config::load_json_file(root + "/" + p.config);
    } catch (const std::runtime_error&) {
      return nlohmann::json();  // unavailable: never shared
    }
    if (!p.overrides.is_null()) j.merge_patch(p.overrides);
    return nlohmann::json{
        {"config", j}, {"rule", p.rule}, {"bottles", p.bottles_stated_spread.value_or(0.0)}};
  };
  const auto ja = merged(a);
  return !ja.is_null() && ja == merged(b);
}

}  // namespace

RunResult run_one(const Policy& policy, const RunSpec& run, const RunOptions& options) {
  if (!policy.config) {
    RunResult r;
    r.available = false;
    return r;
  }
  if (!policy.spec.bottles_stated_spread)
    return run_closed_loop(*policy.config, policy.dose_function(), run, options);
  app::HydrodConfig config = *policy.config;
  config.controller.dosing.bottles = stated_bottles(run.plant, *policy.spec.bottles_stated_spread);
  return run_closed_loop(config, policy.dose_function(), run, options);
}

std::array<std::optional<core::KnownBottle>, core::kPumpCount> stated_bottles(
    const PlantSpec& plant, double spread) {
  // A label is not exact: each stated strength is off by a factor within
  // spread^(+-1/2) (about 1 sigma), the same for every run on this plant.
  std::uint64_t h = 1469598103934665603ULL;  // FNV-1a of the plant's name
  for (const char ch : plant.name) h = (h ^ static_cast<unsigned char>(ch)) * 1099511628211ULL;
  std::mt19937_64 rng(h);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  const reservoir::ReservoirParams fit;
  const auto& s = plant.strengths;
  std::array<std::optional<core::KnownBottle>, core::kPumpCount> out{};
  auto stated = [&](double truth) { return truth * std::pow(spread, u(rng)); };
  out[core::index(core::Pump::ph_up)] =
      core::KnownBottle{stated(fit.ph_up.strong_base_mol_per_l * s.ph_up_strength), 0, spread};
  out[core::index(core::Pump::ph_down)] =
      core::KnownBottle{stated(-fit.ph_down.strong_base_mol_per_l * s.ph_down_strength), 0, spread};
  out[core::index(core::Pump::ab_mix)] =
      core::KnownBottle{0, stated(fit.ab_mix.solids_mg_per_l * s.ab_strength), spread};
  return out;
}

BenchResult run_all(const std::vector<PolicySpec>& policies, const std::vector<RunSpec>& runs,
                    const std::string& source_root, int threads, const RunOptions& options) {
  BenchResult out;
  out.runs = runs;
  // Parsed once per policy and tank volume (the level targets follow the tank).
  std::vector<std::map<double, Policy>> prepared(policies.size());
  for (std::size_t p = 0; p < policies.size(); ++p) {
    out.policies.push_back(policies[p].name);
    for (const auto& r : runs)
      if (!prepared[p].contains(r.plant.volume_l))
        prepared[p].emplace(r.plant.volume_l, prepare_policy(policies[p], source_root, r.plant.volume_l));
    const auto& any = prepared[p].empty() ? prepare_policy(policies[p], source_root) : prepared[p].begin()->second;
    out.unavailable.push_back(any.config ? "" : any.unavailable);
  }
  out.results.assign(policies.size(), std::vector<RunResult>(runs.size()));
  // A policy whose config and rule are those of an earlier one (the shipped
  // config turns adaptive dosing on: `shipped` is `adaptive`) has its runs:
  // every run is a pure function of them.
  std::vector<std::size_t> same_as(policies.size());
  std::vector<std::size_t> distinct;
  for (std::size_t p = 0; p < policies.size(); ++p) {
    same_as[p] = p;
    for (std::size_t q : distinct)
      if (same_policy(policies[p], policies[q], source_root)) same_as[p] = q;
    if (same_as[p] == p) distinct.push_back(p);
  }
  std::atomic<std::size_t> next{0};
  const std::size_t total = distinct.size() * runs.size();
  auto work = [&] {
    for (std::size_t i = next++; i < total; i = next++) {
      const std::size_t p = distinct[i / runs.size()], r = i % runs.size();
      out.results[p][r] = run_one(prepared[p].at(runs[r].plant.volume_l), runs[r], options);
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::max(1, threads); ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  for (std::size_t p = 0; p < policies.size(); ++p)
    if (same_as[p] != p) out.results[p] = out.results[same_as[p]];
  return out;
}

}  // namespace hydro::bench
