// `hydroctl fis tune`'s pure core (tune_fit.hpp): observations from a
// history, the fitted plant, the re-fitted output breakpoints.
#include "tune_fit.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <set>

#include "hydro/bench/loop.hpp"

namespace hydro::tune {

namespace {

using nlohmann::json;
using reservoir::Channel;

// ---- observations ----

// Doses closer than this to the previous one's end belong to its cycle (the
// controller sends a cycle's doses back to back).
constexpr std::int64_t kSameCycleMs = 3000;
// The settled reading: the median over this window (before the first dose,
// and from the end of the mixing wait on).
constexpr std::int64_t kSettleWindowMs = 5000;

std::optional<double> median(std::vector<double> v) {
  if (v.empty()) return std::nullopt;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

struct Window {
  std::optional<double> ph, tds_ppm, volume_l;
};
Window settled(const std::vector<Reading>& readings, std::int64_t from_ms, std::int64_t until_ms) {
  std::vector<double> ph, tds, vol;
  for (const auto& r : readings) {
    if (r.t_ms < from_ms || r.t_ms > until_ms) continue;
    if (r.ph) ph.push_back(*r.ph);
    if (r.tds_ppm) tds.push_back(*r.tds_ppm);
    if (r.volume_l) vol.push_back(*r.volume_l);
  }
  return {median(ph), median(tds), median(vol)};
}

}  // namespace

std::vector<Observation> observations(const std::vector<Reading>& readings, const std::vector<Dose>& doses,
                                      double mix_s, double default_volume_l) {
  std::vector<std::vector<const Dose*>> cycles;
  for (const auto& d : doses) {
    const bool joins = !cycles.empty() && d.created_ms <= std::max(cycles.back().back()->finished_ms,
                                                                   cycles.back().back()->created_ms) +
                                                              kSameCycleMs;
    if (!joins) cycles.emplace_back();
    cycles.back().push_back(&d);
  }
  std::vector<Observation> out;
  const auto mix_ms = static_cast<std::int64_t>(std::llround(mix_s * 1000.0));
  for (std::size_t c = 0; c < cycles.size(); ++c) {
    Observation o;
    bool usable = true;
    std::int64_t last_end = 0;
    for (const Dose* d : cycles[c]) {
      usable = usable && d->done && d->pump != "water";
      last_end = std::max(last_end, d->finished_ms);
      if (d->pump == "ph_up") o.ph_up_ms += d->pulse_ms;
      if (d->pump == "ph_down") o.ph_down_ms += d->pulse_ms;
      if (d->pump == "ab_mix") o.ab_mix_ms += d->pulse_ms;
    }
    if (!usable) continue;
    const std::int64_t first = cycles[c].front()->created_ms;
    const std::int64_t next = c + 1 < cycles.size() ? cycles[c + 1].front()->created_ms
                                                    : std::numeric_limits<std::int64_t>::max();
    const Window before = settled(readings, first - kSettleWindowMs, first);
    const Window after = settled(readings, last_end + mix_ms, std::min(next - 1, last_end + mix_ms + kSettleWindowMs));
    if (!before.ph || !before.tds_ppm || !after.ph || !after.tds_ppm) continue;
    o.ph_before = *before.ph;
    o.tds_before_ppm = *before.tds_ppm;
    o.ph_after = *after.ph;
    o.tds_after_ppm = *after.tds_ppm;
    o.volume_l = before.volume_l.value_or(default_volume_l);
    out.push_back(o);
  }
  return out;
}

// ---- the plant ----

Prediction predict(const reservoir::Strengths& s, const Observation& o) {
  const auto params = reservoir::with_strengths({}, s);
  const double volume = std::clamp(o.volume_l, 2.0, params.capacity_l);
  reservoir::Reservoir r(params, o.ph_before, std::max(o.tds_before_ppm, 0.0), volume);
  const std::pair<Channel, double> pumps[] = {
      {Channel::ab_mix, o.ab_mix_ms}, {Channel::ph_up, o.ph_up_ms}, {Channel::ph_down, o.ph_down_ms}};
  for (const auto& [pump, ms] : pumps) {
    if (ms <= 0) continue;
    r.set_pump(pump, true);
    r.step(ms / 1000.0);
    r.set_pump(pump, false);
  }
  return {r.ph(), r.tds_ppm()};
}

namespace {

constexpr double kMinFactor = 0.05, kMaxFactor = 20.0;

// Golden-section search for the minimum of f over [lo, hi] (f unimodal there).
double golden(const std::function<double(double)>& f, double lo, double hi, int iterations = 40) {
  const double g = (std::sqrt(5.0) - 1.0) / 2.0;
  double a = lo, b = hi, c = b - g * (b - a), d = a + g * (b - a);
  double fc = f(c), fd = f(d);
  for (int i = 0; i < iterations; ++i) {
    if (fc < fd) {
      b = d, d = c, fd = fc, c = b - g * (b - a), fc = f(c);
    } else {
      a = c, c = d, fc = fd, d = a + g * (b - a), fd = f(d);
    }
  }
  return fc < fd ? c : d;
}

// Sum of squared pH errors; a whisper of a prior towards the calibration
// decides between factors the data cannot tell apart.
double ph_cost(const reservoir::Strengths& s, const std::vector<const Observation*>& obs) {
  double e = 0;
  for (const auto* o : obs) {
    try {
      const double d = predict(s, *o).ph - o->ph_after;
      e += d * d;
    } catch (const std::invalid_argument&) {
      e += 100.0;  // outside what the model represents: a bad fit
    }
  }
  const auto prior = [](double x) { return std::log(x) * std::log(x); };
  return e + 1e-6 * (prior(s.buffer_scale) + prior(s.ph_up_strength) + prior(s.ph_down_strength));
}

// For one buffer scale: each bottle's best strength on its own cycles.
double fit_bottles(reservoir::Strengths& s, const std::vector<const Observation*>& up,
                   const std::vector<const Observation*>& down) {
  const auto fit = [&s](double reservoir::Strengths::*bottle, const std::vector<const Observation*>& obs) {
    if (obs.empty()) return;
    s.*bottle = std::exp(golden(
        [&](double x) {
          auto t = s;
          t.*bottle = std::exp(x);
          return ph_cost(t, obs);
        },
        std::log(kMinFactor), std::log(kMaxFactor)));
  };
  fit(&reservoir::Strengths::ph_up_strength, up);
  fit(&reservoir::Strengths::ph_down_strength, down);
  return ph_cost(s, up) + ph_cost(s, down);
}

}  // namespace

FittedPlant fit_plant(const std::vector<Observation>& obs) {
  std::vector<const Observation*> up, down, ab;
  for (const auto& o : obs) {
    if (o.ph_up_ms > 0 && o.ph_down_ms == 0) up.push_back(&o);
    if (o.ph_down_ms > 0 && o.ph_up_ms == 0) down.push_back(&o);
    if (o.ab_mix_ms > 0) ab.push_back(&o);
  }
  const int ph_cycles = static_cast<int>(up.size() + down.size());
  if (ph_cycles < kMinPhCycles)
    throw TuneError("the history has " + std::to_string(ph_cycles) +
                    " dose cycle(s) with one pH bottle and a settled reading after the mixing wait; " +
                    "fitting the reservoir needs at least " + std::to_string(kMinPhCycles));
  FittedPlant p;
  p.ph_up_cycles = static_cast<int>(up.size());
  p.ph_down_cycles = static_cast<int>(down.size());
  p.ab_cycles = static_cast<int>(ab.size());
  std::vector<double> volumes;
  for (const auto& o : obs) volumes.push_back(o.volume_l);
  p.volume_l = *median(volumes);
  auto& s = p.strengths;
  // TDS depends on the AB concentrate alone.
  const auto tds_cost = [&](double ab_strength) {
    auto t = s;
    t.ab_strength = ab_strength;
    double e = 0;
    for (const auto* o : ab) {
      const double d = predict(t, *o).tds_ppm - o->tds_after_ppm;
      e += d * d;
    }
    return e;
  };
  if (!ab.empty())
    s.ab_strength = std::exp(golden([&](double x) { return tds_cost(std::exp(x)); }, std::log(kMinFactor),
                                    std::log(kMaxFactor)));
  // pH: a grid over the buffers (the bottles fitted at each), then a golden
  // search between the best point's neighbours.
  constexpr int kGrid = 25;
  const double lo = std::log(kMinFactor), step = (std::log(kMaxFactor) - lo) / (kGrid - 1);
  const auto cost_at = [&](double log_buffer) {
    auto t = s;
    t.buffer_scale = std::exp(log_buffer);
    return fit_bottles(t, up, down);
  };
  int best = 0;
  double best_cost = std::numeric_limits<double>::infinity();
  for (int i = 0; i < kGrid; ++i)
    if (const double c = cost_at(lo + step * i); c < best_cost) best_cost = c, best = i;
  const double log_buffer = golden(cost_at, lo + step * std::max(best - 1, 0), lo + step * std::min(best + 1, kGrid - 1));
  s.buffer_scale = std::exp(log_buffer);
  fit_bottles(s, up, down);
  double e_ph = 0, e_tds = 0;
  for (const auto& o : obs) {
    const auto pr = predict(s, o);
    e_ph += (pr.ph - o.ph_after) * (pr.ph - o.ph_after);
    e_tds += (pr.tds_ppm - o.tds_after_ppm) * (pr.tds_ppm - o.tds_after_ppm);
  }
  p.rms_ph = std::sqrt(e_ph / static_cast<double>(obs.size()));
  p.rms_tds_ppm = std::sqrt(e_tds / static_cast<double>(obs.size()));
  return p;
}

}  // namespace hydro::tune
