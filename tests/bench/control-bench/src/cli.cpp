// control-bench's command line (tests/bench/control-bench/README.md).
#include "hydro/bench/cli.hpp"

#include <charconv>
#include <chrono>
#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <stdexcept>
#include <thread>

#include "hydro/bench/bench.hpp"
#include "hydro/common/config_reader.hpp"

namespace hydro::bench {

namespace {

const char* kUsage = R"(usage: control-bench [options]
Runs hydrod's controller (hydro::core, with the configured FIS or a baseline
rule) against the reservoir model on a virtual clock, for every policy in the
policy list, and prints the figures per policy (docs/performance.md).

  --set default|regression  which runs (default: default, >= 2000 per policy)
  --seed N                  seed of the random plants and starts (default 1)
  --start PH,TDS            instead of a set: one run from this start on the
                            plant given by the plant options below
  --buffer-scale X  --ph-up-strength X  --ph-down-strength X  --ab-strength X
  --volume-l V  --mix-tau-s S  --noise-mv M  --noise-echo-us U  --ph-offset O
                            the plant of --start (default: the calibrated one,
                            20 L, tau 10 s, noise 3 mV / 10 us, offset 0)
  --policies FILE           policy list (default tests/bench/control-bench/policies.json)
  --policy NAME             run only this policy (repeatable)
  --override JSON           merge patch applied to every policy's config
  --hours H                 length of each run (default 2)
  --tick-ms MS              controller tick (default: at every READ; 100 = hydrod's)
  --threads N               worker threads (default 2); results do not depend on it
  --root DIR                source tree the config paths are relative to
  --csv                     the summary as CSV instead of a table
  --by-plant                also: per plant, % in band at 2 h / % with a reversal
  --runs-csv FILE           every run as CSV (doses included)
  --svg FILE                cycles-to-band and overshoot distributions
  --help                    this text
)";

double number(const std::string& option, const std::string& text, double lo, double hi) {
  double v = 0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, v);
  if (ec != std::errc{} || ptr != end || !std::isfinite(v))
    throw std::invalid_argument(option + ": expected a number, got '" + text + "'");
  if (v < lo || v > hi)
    throw std::invalid_argument(option + ": must be within " + std::to_string(lo) + ".." + std::to_string(hi) +
                                ", got " + text);
  return v;
}

void write_file(const std::string& path, const std::string& text) {
  std::ofstream f(path);
  f << text;
  if (!f) throw std::runtime_error("cannot write " + path);
}

struct Args {
  std::string set = "default";
  std::uint64_t seed = 1;
  std::optional<StartSpec> start;
  PlantSpec plant = [] {
    PlantSpec p;
    p.name = "command line";
    return p;
  }();
  std::string policies_file;
  std::vector<std::string> only;
  nlohmann::json overrides;
  RunOptions run;
  int threads = 2;
  std::string root;
  bool csv = false, by_plant = false;
  std::string runs_csv, svg;
};

Args parse(const std::vector<std::string>& argv, const std::string& default_root) {
  Args a;
  a.root = default_root;
  auto& s = a.plant.strengths;
  using Setter = std::function<void(const std::string&, const std::string&)>;
  const std::map<std::string, Setter> options = {
      {"--set",
       [&](const std::string& k, const std::string& v) {
         if (v != "default" && v != "regression") throw std::invalid_argument(k + ": default or regression, got " + v);
         a.set = v;
       }},
      {"--seed", [&](const std::string& k, const std::string& v) { a.seed = std::uint64_t(number(k, v, 0, 1e15)); }},
      {"--start",
       [&](const std::string& k, const std::string& v) {
         const auto comma = v.find(',');
         if (comma == std::string::npos) throw std::invalid_argument(k + ": expected PH,TDS, got " + v);
         a.start = StartSpec{number(k, v.substr(0, comma), 0, 14), number(k, v.substr(comma + 1), 0, 3000), "start"};
       }},
      {"--buffer-scale", [&](const std::string& k, const std::string& v) { s.buffer_scale = number(k, v, 0, 100); }},
      {"--ph-up-strength", [&](const std::string& k, const std::string& v) { s.ph_up_strength = number(k, v, 0.01, 100); }},
      {"--ph-down-strength",
       [&](const std::string& k, const std::string& v) { s.ph_down_strength = number(k, v, 0.01, 100); }},
      {"--ab-strength", [&](const std::string& k, const std::string& v) { s.ab_strength = number(k, v, 0.01, 100); }},
      {"--volume-l", [&](const std::string& k, const std::string& v) { a.plant.volume_l = number(k, v, 2, 25); }},
      {"--mix-tau-s", [&](const std::string& k, const std::string& v) { a.plant.mix_tau_s = number(k, v, 0.01, 3600); }},
      {"--noise-mv", [&](const std::string& k, const std::string& v) { a.plant.noise_mv = number(k, v, 0, 1000); }},
      {"--noise-echo-us",
       [&](const std::string& k, const std::string& v) { a.plant.noise_echo_us = number(k, v, 0, 10000); }},
      {"--ph-offset", [&](const std::string& k, const std::string& v) { a.plant.ph_offset = number(k, v, -7, 7); }},
      {"--policies", [&](const std::string&, const std::string& v) { a.policies_file = v; }},
      {"--policy", [&](const std::string&, const std::string& v) { a.only.push_back(v); }},
      {"--override",
       [&](const std::string& k, const std::string& v) {
         a.overrides = config::parse_json_text(v, k);
         if (!a.overrides.is_object()) throw std::invalid_argument(k + ": expected a JSON object");
       }},
      {"--hours", [&](const std::string& k, const std::string& v) { a.run.duration_s = 3600 * number(k, v, 0.01, 48); }},
      {"--tick-ms", [&](const std::string& k, const std::string& v) { a.run.tick_ms = int(number(k, v, 1, 60000)); }},
      {"--threads", [&](const std::string& k, const std::string& v) { a.threads = int(number(k, v, 1, 64)); }},
      {"--root", [&](const std::string&, const std::string& v) { a.root = v; }},
      {"--runs-csv", [&](const std::string&, const std::string& v) { a.runs_csv = v; }},
      {"--svg", [&](const std::string&, const std::string& v) { a.svg = v; }},
  };
  for (std::size_t i = 0; i < argv.size(); ++i) {
    if (argv[i] == "--csv" || argv[i] == "--by-plant") {
      (argv[i] == "--csv" ? a.csv : a.by_plant) = true;
      continue;
    }
    const auto it = options.find(argv[i]);
    if (it == options.end()) throw std::invalid_argument("unknown option '" + argv[i] + "' (see --help)");
    if (i + 1 >= argv.size()) throw std::invalid_argument(argv[i] + ": missing value");
    it->second(argv[i], argv[i + 1]);
    ++i;
  }
  if (a.policies_file.empty()) a.policies_file = a.root + "/tests/bench/control-bench/policies.json";
  return a;
}

std::vector<PolicySpec> select(std::vector<PolicySpec> all, const Args& a) {
  std::vector<PolicySpec> out;
  for (auto& p : all) {
    if (!a.only.empty() && std::find(a.only.begin(), a.only.end(), p.name) == a.only.end()) continue;
    if (!a.overrides.is_null()) {
      if (p.overrides.is_null()) p.overrides = nlohmann::json::object();
      p.overrides.merge_patch(a.overrides);
    }
    out.push_back(std::move(p));
  }
  for (const auto& name : a.only)
    if (std::none_of(out.begin(), out.end(), [&](const PolicySpec& p) { return p.name == name; }))
      throw std::invalid_argument("--policy " + name + ": not in the policy list");
  return out;
}

// One run per policy, with its doses: for reproducing a single case.
void print_single(const BenchResult& r, std::ostream& out) {
  for (std::size_t p = 0; p < r.policies.size(); ++p) {
    out << r.policies[p] << ":";
    if (!r.unavailable[p].empty()) {
      out << " unavailable: " << r.unavailable[p] << "\n";
      continue;
    }
    const auto& res = r.results[p][0];
    for (const auto& d : res.doses)
      out << " " << core::to_string(d.pump) << " " << d.pulse_ms << " ms at pH " << std::round(d.ph_before * 100) / 100
          << ";";
    out << " end pH " << std::round(res.end_ph * 100) / 100 << ", " << std::round(res.end_tds_ppm) << " ppm, "
        << (res.in_band_end ? "in band" : "OUT of band") << "; cycles to band "
        << (res.cycles_to_band ? std::to_string(*res.cycles_to_band) : std::string("never")) << " (oracle "
        << res.oracle_cycles << "), reversals " << res.reversals << ", overshoot "
        << std::round(res.overshoot_ph * 100) / 100 << " pH\n";
    for (const auto& a : res.alarms) out << "  alarm " << a << "\n";
  }
}

}  // namespace

int run_cli(const std::vector<std::string>& argv, const std::string& default_root, std::ostream& out,
            std::ostream& err) {
  if (std::find(argv.begin(), argv.end(), "--help") != argv.end()) {
    out << kUsage;
    return 0;
  }
  try {
    const Args a = parse(argv, default_root);
    const auto policies = select(load_policies(a.policies_file), a);
    const auto runs = a.start ? std::vector<RunSpec>{{a.plant, *a.start, a.seed}}
                      : a.set == "regression" ? regression_runs()
                                              : default_runs(a.seed);
    const auto t0 = std::chrono::steady_clock::now();
    const auto result = run_all(policies, runs, a.root, a.threads, a.run);
    const double took_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (a.start) {
      print_single(result, out);
      return 0;
    }
    const auto summaries = summarize(result);
    out << (a.csv ? table_csv(summaries) : table_text(summaries));
    if (a.by_plant) out << "\n" << table_by_plant(result);
    if (!a.runs_csv.empty()) write_file(a.runs_csv, runs_csv(result));
    if (!a.svg.empty()) write_file(a.svg, svg(result, summaries));
    // Speed goes to stderr: the figures on stdout do not depend on the machine.
    err << "control-bench: " << runs.size() << " runs x " << policies.size() << " policies in " << took_s
        << " s on " << a.threads << " threads\n";
    return 0;
  } catch (const std::invalid_argument& e) {
    err << "control-bench: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    err << "control-bench: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace hydro::bench
