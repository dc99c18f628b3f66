// ns per full inference (pH, TDS -> all three pump times) of our engine and of
// fuzzylite at its default centroid resolution, on the same 10,000 random
// inputs in the same run; prints medians and the ratio at the end.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "../fis/fuzzylite_reference.hpp"
#include "../fis/support.hpp"
#include "hydro/fis/fis.hpp"

namespace {

using hydro::fis::DosingFis;

constexpr std::size_t kInputs = 10'000;
constexpr int kFuzzyliteDefaultResolution = 100;

const DosingFis& paper_fis() { return hydro::fis::testing::paper(); }

const std::vector<std::array<double, 2>>& random_inputs() {
  static const auto inputs = hydro::fis::testing::random_readings(kInputs, 20240611);
  return inputs;
}

void set_per_inference(benchmark::State& state) {
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(kInputs));
  // Seconds per inference; the console shows it with an SI prefix (e.g. "98n").
  state.counters["per_inference"] = benchmark::Counter(
      static_cast<double>(kInputs),
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

void BM_hydroctl_exact(benchmark::State& state) {
  const DosingFis& fis = paper_fis();
  const auto& in = random_inputs();
  for (auto _ : state) {
    for (const auto& x : in) {
      const auto d = fis(x[0], x[1]);
      benchmark::DoNotOptimize(d);
    }
  }
  set_per_inference(state);
}
BENCHMARK(BM_hydroctl_exact)->Unit(benchmark::kMillisecond);

void BM_fuzzylite_resolution_100(benchmark::State& state) {
  hydro::fis::testing::Fuzzylite fl(paper_fis().fis(), kFuzzyliteDefaultResolution);
  const auto& in = random_inputs();
  std::array<double, 3> out{};
  for (auto _ : state) {
    for (const auto& x : in) {
      fl.infer(paper_fis().inputs(x[0], x[1]), out);
      benchmark::DoNotOptimize(out);
    }
  }
  set_per_inference(state);
}
BENCHMARK(BM_fuzzylite_resolution_100)->Unit(benchmark::kMillisecond);

// Console output as usual, plus the medians kept for the summary line.
class Reporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const auto& r : runs) {
      if (r.aggregate_name == "median" || (r.run_type == Run::RT_Iteration && !medians_seen_))
        ns_[r.run_name.function_name] = r.counters.at("per_inference").value * 1e9;
      if (r.aggregate_name == "median") medians_seen_ = true;
    }
    ConsoleReporter::ReportRuns(runs);
  }
  std::map<std::string, double> ns_;
  bool medians_seen_ = false;
};

}  // namespace

int main(int argc, char** argv) {
  // Medians of 9 repetitions unless the caller chooses otherwise.
  std::vector<char*> args(argv, argv + argc);
  std::string reps = "--benchmark_repetitions=9", only = "--benchmark_report_aggregates_only=true";
  bool has_reps = false;
  for (int i = 1; i < argc; ++i) has_reps |= std::string(argv[i]).rfind("--benchmark_repetitions", 0) == 0;
  if (!has_reps) {
    args.push_back(reps.data());
    args.push_back(only.data());
  }
  int n = static_cast<int>(args.size());
  benchmark::Initialize(&n, args.data());
  if (benchmark::ReportUnrecognizedArguments(n, args.data())) return 1;
  Reporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();

  // Exactness beside speed: the largest gap to fuzzylite at its default resolution.
  hydro::fis::testing::Fuzzylite fl(paper_fis().fis(), kFuzzyliteDefaultResolution);
  double max_diff = 0;
  std::array<double, 3> ref{};
  for (const auto& x : random_inputs()) {
    const auto in = paper_fis().inputs(x[0], x[1]);
    std::array<double, 3> ours{};
    std::array<bool, 3> fired{};
    paper_fis().fis().infer(in, ours, fired);
    fl.infer(in, ref);
    for (std::size_t o = 0; o < 3; ++o)
      max_diff = std::max(max_diff, std::abs(ours[o] - (std::isnan(ref[o]) ? 0.0 : ref[o])));
  }
  const auto ours = reporter.ns_.find("BM_hydroctl_exact");
  const auto theirs = reporter.ns_.find("BM_fuzzylite_resolution_100");
  if (ours != reporter.ns_.end() && theirs != reporter.ns_.end())
    std::printf("\nsummary (%zu random inputs, pH 0-14, TDS 0-2000 ppm, config/paper.json):\n"
                "  hydroctl exact centroid      %10.1f ns per inference\n"
                "  fuzzylite resolution %-4d    %10.1f ns per inference\n"
                "  ratio                        %10.1f x faster\n"
                "  max |hydroctl - fuzzylite@%d| = %.3f ms (sampling error of fuzzylite)\n",
                kInputs, ours->second, kFuzzyliteDefaultResolution, theirs->second,
                theirs->second / ours->second, kFuzzyliteDefaultResolution, max_diff);
  return 0;
}
