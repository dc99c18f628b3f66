// `hydroctl fis tune`'s pure core, second half (tune_fit.hpp): the pH
// outputs' breakpoints re-fitted on the fitted plant with control-bench's
// closed loop. The paper's suggestion: pH control "can be optimized again by
// rearranging the degree of membership of the fuzzy set".
#include <algorithm>
#include <cmath>
#include <memory>
#include <set>

#include "hydro/bench/loop.hpp"
#include "tune_fit.hpp"

namespace hydro::tune {

namespace {

using nlohmann::json;

// An output's breakpoints above 0 ms and its universe's minimum (every
// term's x), sorted and distinct: for the shipped and the paper's pH outputs
// 300, 1800 (the ends of the `fast` plateau and of the `slow` ramp) and 3000
// (the universe's end, where `slow` stops). 0 stays where it is: the shipped
// `off` term peaks there and `fast` steps up there, below it no dose exists.
std::vector<double> knots(const json& output) {
  const double lo = std::max(0.0, output.at("min").get<double>());
  std::set<double> xs;
  for (const auto& t : output.at("terms"))
    for (const auto& p : t.at("points"))
      if (const double x = p.at(0).get<double>(); x > lo) xs.insert(x);
  return {xs.begin(), xs.end()};
}

// Two factors move the knots: `scale` all of them, so every dose of the
// output scales by it (the centroid of terms stretched along x from 0
// stretches alike), and `shape` those below the highest interior one on top,
// which moves where doses grow from small to large. nullopt when they would
// not stay strictly increasing inside the universe.
std::optional<std::vector<double>> moved(const std::vector<double>& k, double scale, double shape, double hi) {
  std::vector<double> y(k.size());
  for (std::size_t i = 0; i < k.size(); ++i) {
    const bool low = i + 2 < k.size() || (i + 1 < k.size() && k.back() < hi);
    y[i] = std::round(k[i] * scale * (low ? shape : 1.0));
  }
  for (std::size_t i = 0; i < y.size(); ++i)
    if (y[i] <= 0 || y[i] > hi || (i > 0 && y[i] <= y[i - 1])) return std::nullopt;
  return y;
}

// The output's points moved from knots `from` to `to`. A term that stayed
// up to the universe's end now ends where its last point moved, with a
// vertical step down (mu keeps the last point's value to the right).
json with_knots(json fis, const std::string& name, const std::vector<double>& from, const std::vector<double>& to) {
  for (auto& o : fis.at("outputs")) {
    if (o.at("name") != name) continue;
    const double hi = o.at("max").get<double>();
    for (auto& t : o.at("terms")) {
      auto& points = t.at("points");
      for (auto& p : points) {
        const auto it = std::find(from.begin(), from.end(), p.at(0).get<double>());
        if (it != from.end()) p[0] = to[static_cast<std::size_t>(it - from.begin())];
      }
      const auto& last = points.back();
      if (last.at(0).get<double>() < hi && last.at(1).get<double>() > 0) points.push_back({last.at(0), 0});
    }
  }
  return fis;
}

const json* output_named(const json& fis, const std::string& name) {
  for (const auto& o : fis.at("outputs"))
    if (o.at("name") == name) return &o;
  return nullptr;
}

// The config the runs use: the grower's, plain FIS, level control at the tank.
app::HydrodConfig run_config(app::HydrodConfig c, const json& fis_json, double volume_l) {
  config::Issues issues;
  auto fis = fis::parse_dosing_fis(&fis_json, "fis", issues);
  if (!fis) {
    std::string why;
    for (const auto& e : issues.errors()) why += "\n  " + e.str();
    throw TuneError("the FIS does not validate:" + why);
  }
  c.fis = std::make_shared<const fis::DosingFis>(std::move(*fis));
  c.controller.control.adaptive = false;
  auto& level = c.controller.level;
  level.target_l = std::min(volume_l, 24.0);
  level.low_l = level.target_l - 1.0;
  level.high_l = std::min(level.target_l + 4.0, 25.0);
  return c;
}

Figures run_starts(const app::HydrodConfig& c, const FittedPlant& plant, const std::vector<double>& starts,
                   const TuneOptions& o) {
  const auto& band = c.controller.control.band;
  const double tds = (band.tds_min_ppm + band.tds_max_ppm) / 2.0;
  const auto fis = c.fis;
  const core::FisFunction dose = [fis](double ph, double tds_ppm) {
    const auto d = (*fis)(ph, tds_ppm);
    return core::FisOutput{d.ph_up_ms, d.ph_down_ms, d.ab_mix_ms, d.ph_up_fired, d.ph_down_fired, d.ab_mix_fired};
  };
  Figures f;
  bench::RunOptions ro;
  ro.duration_s = o.hours * 3600.0;
  for (const double ph : starts) {
    bench::RunSpec run;
    run.plant.name = "fitted";
    run.plant.strengths = plant.strengths;
    run.plant.volume_l = plant.volume_l;
    run.start = {ph, tds, "tune"};
    const auto r = bench::run_closed_loop(c, dose, run, ro);
    ++f.runs;
    f.in_band += r.in_band_end ? 1 : 0;
    if (r.cycles_to_band) {
      f.cycles_total += *r.cycles_to_band;
      f.cycles_max = std::max(f.cycles_max, *r.cycles_to_band);
    }
    f.reversal_runs += r.reversals > 0 ? 1 : 0;
    f.overshoot_runs += r.overshoot_ph > 0 ? 1 : 0;
    f.overshoot_max_ph = std::max(f.overshoot_max_ph, r.overshoot_ph);
  }
  return f;
}

Figures& operator+=(Figures& a, const Figures& b) {
  a.runs += b.runs, a.in_band += b.in_band, a.cycles_total += b.cycles_total;
  a.cycles_max = std::max(a.cycles_max, b.cycles_max);
  a.reversal_runs += b.reversal_runs, a.overshoot_runs += b.overshoot_runs;
  a.overshoot_max_ph = std::max(a.overshoot_max_ph, b.overshoot_max_ph);
  return a;
}

// Fewest cycles among the FIS that end in band without crossing it or
// reversing; any failure costs more than every cycle count.
double score(const Figures& f) {
  const int failures = (f.runs - f.in_band) + f.overshoot_runs + f.reversal_runs;
  return 1e4 * failures + f.cycles_total;
}

// A tuned FIS must be no worse than the one it replaces on every count:
// the score alone would trade a run that no longer ends in band for two
// that no longer reverse.
bool no_worse(const Figures& f, const Figures& base) {
  return f.in_band >= base.in_band && f.reversal_runs <= base.reversal_runs &&
         f.overshoot_runs <= base.overshoot_runs;
}

// One pH output: a coarse grid of (scale, shape), then finer ones around
// the best, each scored on every start (a pH Up change also moves the
// alkaline runs that overshoot). Ties go to the smaller change. `figures`:
// in, those of `fis` as it is; out, those of the tuned one.
OutputTuning tune_output(const app::HydrodConfig& config, json& fis, const std::string& name,
                         const FittedPlant& plant, const TuneOptions& o, Figures& figures) {
  OutputTuning t{name, true, {}, {}};
  const json* out = output_named(fis, name);
  if (out == nullptr) throw TuneError("the FIS has no output '" + name + "'");
  const double hi = out->at("max").get<double>();
  t.knots_before = t.knots_after = knots(*out);
  if (t.knots_before.empty()) throw TuneError("output '" + name + "' has no breakpoint inside its universe");
  struct Candidate {
    double kl, kh;  // scale, shape
    double score;
    Figures figures;
  };
  const Figures base = figures;
  Candidate best{1, 1, score(base), base};  // the untouched FIS
  const auto consider = [&](double kl, double kh) {
    const auto y = moved(t.knots_before, kl, kh, hi);
    if (!y) return;
    const Figures f = evaluate(config, with_knots(fis, name, t.knots_before, *y), plant, o);
    if (!no_worse(f, base)) return;
    const double s = score(f) + 1e-3 * (std::abs(std::log(kl)) + std::abs(std::log(kh)));
    if (s < best.score) best = {kl, kh, s, f};
  };
  auto search = [&](double centre_kl, double centre_kh, double ratio, int half) {
    for (int i = -half; i <= half; ++i)
      for (int j = -half; j <= half; ++j)
        consider(centre_kl * std::pow(ratio, i), centre_kh * std::pow(ratio, j));
  };
  // scale 0.08 .. 1.2, shape 0.25 .. 4 (ratio 1.6 apart), then finer around the best
  search(0.31, 1.0, 1.6, 3);
  search(best.kl, best.kh, 1.25, 1);
  search(best.kl, best.kh, 1.1, 1);
  if (best.kl != 1 || best.kh != 1) {  // a moved FIS won: moved() gave it
    t.knots_after = *moved(t.knots_before, best.kl, best.kh, hi);
    fis = with_knots(fis, name, t.knots_before, t.knots_after);
  }
  figures = best.figures;
  return t;
}

}  // namespace

Figures evaluate(const app::HydrodConfig& config, const json& fis_json, const FittedPlant& plant,
                 const TuneOptions& options) {
  const auto c = run_config(config, fis_json, plant.volume_l);
  Figures f = run_starts(c, plant, options.acid_starts, options);
  f += run_starts(c, plant, options.alkaline_starts, options);
  return f;
}

TuneResult tune_fis(const app::HydrodConfig& config, const json& fis_json, const FittedPlant& plant,
                    const TuneOptions& options) {
  TuneResult r;
  r.fis = fis_json;
  r.before = r.after = evaluate(config, fis_json, plant, options);
  const std::pair<const char*, int> outputs[] = {{"ph_up", plant.ph_up_cycles},
                                                 {"ph_down", plant.ph_down_cycles}};
  for (const auto& [name, cycles] : outputs) {
    if (cycles == 0) {  // nothing learned about this bottle: its terms stay
      const json* out = output_named(r.fis, name);
      if (out == nullptr) throw TuneError(std::string("the FIS has no output '") + name + "'");
      r.outputs.push_back({name, false, knots(*out), knots(*out)});
      continue;
    }
    r.outputs.push_back(tune_output(config, r.fis, name, plant, options, r.after));
  }
  return r;
}

}  // namespace hydro::tune
