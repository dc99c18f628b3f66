// control-bench's command line (tests/bench/control-bench/README.md).
#include "hydro/bench/cli.hpp"

#include <chrono>
#include <cmath>
#include <fstream>
#include <stdexcept>
#include <thread>

#include "hydro/bench/bench.hpp"
#include "hydro/common/config_reader.hpp"
#include "hydro/common/options.hpp"

namespace hydro::bench {

namespace {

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
  bool grow = false;
  std::optional<double> days;  // --grow: default 30 (3 for --set regression)
  std::string grow_name;        // --grow: only the grows whose name holds this
};

// The rows of control-bench's command line, writing into `a`.
options::Parser parser(Args& a) {
  using options::parse_number;
  options::Parser cli("control-bench [options]",
                      "Runs hydrod's controller (hydro::core, with the configured FIS or a baseline\n"
                      "rule) against the reservoir model on a virtual clock, for every policy in the\n"
                      "policy list, and prints the figures per policy (docs/performance.md).");
  auto& s = a.plant.strengths;
  cli.value("--set", "default|regression", "which runs (default: default, >= 2000 per policy)",
            [&a](const std::string& v) {
              if (v != "default" && v != "regression") throw std::invalid_argument("default or regression, got " + v);
              a.set = v;
            });
  cli.value("--seed", "N", "seed of the random plants and starts (default 1)",
            [&a](const std::string& v) { a.seed = static_cast<std::uint64_t>(parse_number(v, 0, 1e15)); });
  cli.value("--start", "PH,TDS",
            "instead of a set: one run from this start on the\nplant given by the plant options below",
            [&a](const std::string& v) {
              const auto comma = v.find(',');
              if (comma == std::string::npos) throw std::invalid_argument("expected PH,TDS, got " + v);
              a.start = StartSpec{parse_number(v.substr(0, comma), 0, 14), parse_number(v.substr(comma + 1), 0, 3000),
                                  "start"};
            });
  const char* plant = "the plant of --start (default: the calibrated one)";
  cli.number("--buffer-scale", "X", plant, s.buffer_scale, 0, 100);
  cli.number("--ph-up-strength", "X", plant, s.ph_up_strength, 0.01, 100);
  cli.number("--ph-down-strength", "X", plant, s.ph_down_strength, 0.01, 100);
  cli.number("--ab-strength", "X", plant, s.ab_strength, 0.01, 100);
  cli.number("--volume-l", "V", "the plant of --start (default 20 L)", a.plant.volume_l, 2, 25);
  cli.number("--mix-tau-s", "S", "the plant of --start (default 10 s)", a.plant.mix_tau_s, 0.01, 3600);
  cli.number("--noise-mv", "M", "the plant of --start (default 3 mV)", a.plant.noise_mv, 0, 1000);
  cli.number("--noise-echo-us", "U", "the plant of --start (default 10 us)", a.plant.noise_echo_us, 0, 10000);
  cli.number("--ph-offset", "O", "the plant of --start (default 0)", a.plant.ph_offset, -7, 7);
  cli.value("--policies", "FILE", "policy list (default tests/bench/control-bench/policies.json)", a.policies_file);
  cli.value("--policy", "NAME", "run only this policy (repeatable)",
            [&a](const std::string& v) { a.only.push_back(v); });
  cli.value("--override", "JSON", "merge patch applied to every policy's config", [&a](const std::string& v) {
    a.overrides = config::parse_json_text(v, "--override");
    if (!a.overrides.is_object()) throw std::invalid_argument("expected a JSON object");
  });
  cli.value("--hours", "H", "length of each run (default 2)",
            [&a](const std::string& v) { a.run.duration_s = 3600 * parse_number(v, 0.01, 48); });
  cli.value("--tick-ms", "MS", "controller tick (default: at every READ; 100 = hydrod's)",
            [&a](const std::string& v) { a.run.tick_ms = static_cast<int>(parse_number(v, 1, 60000)); });
  cli.value("--threads", "N", "worker threads (default 2); results do not depend on it",
            [&a](const std::string& v) { a.threads = static_cast<int>(parse_number(v, 1, 64)); });
  cli.value("--root", "DIR", "source tree the config paths are relative to", a.root);
  cli.flag("--trace", "with --start (or --grow-name): every cycle event of the run", a.run.trace);
  cli.flag("--csv", "the summary as CSV instead of a table", a.csv);
  cli.flag("--by-plant", "also: per plant, % in band at 2 h / % with a reversal\n(--grow: per grow, % pH in band / worst excursion / pH doses a day / pH SD / reversals)", a.by_plant);
  cli.value("--runs-csv", "FILE", "every run as CSV (doses included)", a.runs_csv);
  cli.value("--svg", "FILE", "cycles-to-band and overshoot distributions\n(--grow: a DIR, one grow per policy)",
            a.svg);
  cli.flag("--grow", "whole crop cycles instead of first tanks (docs/performance.md)", a.grow);
  cli.value("--days", "N", "--grow: days per grow (default 30; 3 for --set regression)",
            [&a](const std::string& v) { a.days = parse_number(v, 0.01, 365); });
  cli.value("--grow-name", "TEXT", "--grow: only the grows whose name contains TEXT", a.grow_name);
  return cli;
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
    for (const auto& e : res.events) out << "  " << e << "\n";
  }
}

// --grow: every policy on every grow, the grow table.
int run_grow(const Args& a, const std::vector<PolicySpec>& policies, std::ostream& out, std::ostream& err) {
  const bool regression = a.set == "regression";
  const double days = a.days.value_or(regression ? 3.0 : 30.0);
  auto runs = regression ? regression_grows() : default_grows(days);
  std::erase_if(runs, [&](const RunSpec& r) { return r.plant.name.find(a.grow_name) == std::string::npos; });
  if (runs.empty()) throw std::invalid_argument("no grow's name contains \"" + a.grow_name + "\"");
  if (a.run.trace && runs.size() > 1) throw std::invalid_argument("--trace needs --grow-name naming one grow");
  RunOptions options = a.run;
  options.duration_s = days * 86'400.0;
  const auto t0 = std::chrono::steady_clock::now();
  const auto result = run_all(policies, runs, a.root, a.threads, options);
  const double took_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto summaries = summarize_grows(result);
  out << (a.csv ? grow_table_csv(summaries) : grow_table_text(summaries));
  if (a.by_plant) out << "\n" << grow_by_run(result);
  if (a.run.trace) print_single(result, out);
  if (!a.runs_csv.empty()) write_file(a.runs_csv, runs_csv(result));
  if (!a.svg.empty()) {
    for (std::size_t p = 0; p < result.policies.size(); ++p) {
      if (!result.unavailable[p].empty()) continue;
      const auto band = prepare_policy(policies[p], a.root).config->controller.control.band;
      write_file(a.svg + "/grow-" + result.policies[p] + ".svg", grow_svg(result, p, 0, band));
    }
  }
  err << "control-bench: " << runs.size() << " grows of " << days << " days x " << policies.size()
      << " policies in " << took_s << " s on " << a.threads << " threads\n";
  return 0;
}

}  // namespace

int run_cli(const std::vector<std::string>& argv, const std::string& default_root, std::ostream& out,
            std::ostream& err) {
  try {
    Args a;
    a.root = default_root;
    const options::Parser cli = parser(a);
    if (!cli.parse(argv)) {
      out << cli.help();
      return 0;
    }
    if (a.policies_file.empty()) a.policies_file = a.root + "/tests/bench/control-bench/policies.json";
    const auto policies = select(load_policies(a.policies_file), a);
    if (a.grow) {
      if (a.start) throw std::invalid_argument("--grow runs the grow set; --start is for first tanks");
      return run_grow(a, policies, out, err);
    }
    if (a.days) throw std::invalid_argument("--days is for --grow");
    const auto runs = a.start ? std::vector<RunSpec>{{a.plant, *a.start, a.seed, std::nullopt}}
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
    if (!a.csv) {
      const auto bound = oracle_plus1_bound(result);
      out << "\nWhat no policy can do: " << bound.beyond << " of these " << bound.runs
          << " runs need three pH doses where the exact dose needs one,\n"
             "for any controller that learns from settled readings and never takes a plant\n"
             "of the issue's ranges more than "
          << kOvershootGoalPh
          << " pH past the far edge: cycles <= oracle+1\n"
             "is at most "
          << std::round(bound.pct * 10) / 10 << " % (docs/performance.md).\n";
    }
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
