#include "hydro/core/response.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace hydro::core {

namespace {

// The prior: a typical reservoir, the paper's (docs/reservoir-model.md fits
// these to Table II). Buffer acids per litre (pKa, mol/L)...
struct Buffer { double pka, mol_per_l; };
constexpr std::array<Buffer, 4> kBuffers{{{4.76, 3.38e-3}, {6.35, 2.76e-3}, {7.20, 1.26e-3},
                                          {9.25, 6.12e-3}}};
// ...and bottles: about 1 M base / acid, AB mix ~87 g of solids per litre.
constexpr double kPhUpMolPerL = 1.053;
constexpr double kPhDownMolPerL = 0.995;
constexpr double kAbMgPerL = 86'800.0;

// The grid the posterior lives on: multiples of the prior value.
constexpr int kStrengthSteps = 41;
constexpr double kStrengthSpan = 4.0;  // 1/4 .. 4
constexpr int kBufferSteps = 41;
constexpr double kBufferSpan = 8.0;    // 1/8 .. 8
constexpr int kAbSteps = 121;
constexpr double kAbSpan = 8.0;

// Measurement: the model is good to ~10 % of a dose; a settled reading (the
// median of settle_samples READs, each a median of 9 conversions) to about
// one ADC count: 0.017 pH, 2 ppm at 1000 ppm (with margin: 4).
constexpr double kModelRel = 0.10;
constexpr double kPhNoise = 0.015;
constexpr double kTdsNoise = 4.0;

// AB mix's share of the prior's spread: one unknown, where a pH pump has two.
constexpr double kAbSpreadShare = 0.6;

// The least total weight forgetting leaves a pump's doses (Forgetting).
constexpr double kMinRemembered = 1.0;

constexpr double kLn10 = std::numbers::ln10;
constexpr double kKw = 1e-14;

using Basis = PumpResponse::Basis;
// cb = W(pH) + c * B(pH); beta = dcb/dpH = Wd(pH) + c * Bd(pH).
Basis basis(double ph) {
  const double h = std::pow(10.0, -ph);
  Basis r{kKw / h - h, 0.0, kLn10 * (h + kKw / h), 0.0};
  for (const auto& buf : kBuffers) {
    const double ka = std::pow(10.0, -buf.pka);
    r.b += buf.mol_per_l * ka / (ka + h);
    r.bd += kLn10 * buf.mol_per_l * ka * h / ((ka + h) * (ka + h));
  }
  return r;
}

double grid_value(int i, int steps, double span) {
  return std::exp(std::log(span) * (2.0 * i / (steps - 1) - 1.0));
}

double sign_of(Pump p) { return p == Pump::ph_down ? -1.0 : 1.0; }
bool is_ph(Pump p) { return p == Pump::ph_up || p == Pump::ph_down; }

}  // namespace

bool is_dosing_pump(Pump p) { return p != Pump::water; }

void forget_tank(ResponseState& state) {
  for (Pump p : {Pump::ph_up, Pump::ph_down})
    for (auto& o : state.doses[index(p)]) o.previous_tank = true;
}

std::optional<std::string> validate_observation(Pump pump, const DoseObservation& o) {
  const bool ph = is_ph(pump);
  const double hi = ph ? 14.0 : 5000.0;
  for (const double v : {o.before, o.after})
    if (!std::isfinite(v) || v < 0 || v > hi)
      return std::string(ph ? "pH" : "TDS") + " must lie within 0.." + (ph ? "14" : "5000");
  const bool forward = sign_of(pump) * (o.after - o.before) > 0;
  if (!forward)
    return std::string("after must be ") + (pump == Pump::ph_down ? "below" : "above") +
           " before for " + to_string(pump);
  if (o.pulse_ms < 1 || o.pulse_ms > firmware_max_ms(pump))
    return "pulse_ms must lie within 1.." + std::to_string(firmware_max_ms(pump));
  if (!std::isfinite(o.volume_l) || o.volume_l <= 0 || o.volume_l > 100000)
    return "volume_l must lie within 0..100000 (exclusive of 0)";
  if (o.wall_ms < 0) return "wall_ms must not be negative";
  return std::nullopt;
}

namespace {

struct Seen {
  DoseObservation o;
  Basis b0, b1;
  double weight = 1;  // Forgetting
};
double weight_of(Pump pump, const DoseObservation& o, const Forgetting& f) {
  if (!(f.memory_days > 0)) return 1.0;
  const double age_days = std::max(0.0, static_cast<double>(f.now_ms - o.wall_ms) / 86'400'000.0);
  double x = age_days / f.memory_days;
  if (is_ph(pump) && f.tank_l > 0) x += std::max(0.0, f.water_l - o.water_l) / f.tank_l;
  return std::exp(-x);
}
std::vector<Seen> seen_of(Pump pump, const std::vector<DoseObservation>& doses, const Forgetting& f) {
  std::vector<Seen> seen;
  double total = 0;
  for (const auto& o : doses) {
    seen.push_back({o, is_ph(pump) ? basis(o.before) : Basis{}, is_ph(pump) ? basis(o.after) : Basis{},
                    weight_of(pump, o, f)});
    total += seen.back().weight;
  }
  // Forgetting widens what the doses showed, down to one dose's worth: it
  // never hands the pump back to the typical reservoir of the prior, which
  // a reservoir dosed rarely (a strong buffer) may be far from.
  if (total > 0 && total < kMinRemembered)
    for (auto& s : seen) s.weight *= kMinRemembered / total;
  return seen;
}

// log p(doses | inv_q, c): each dose's ms against the ms the model needs for
// the same move, with the model's error and the readings' noise.
double log_likelihood(Pump pump, const std::vector<Seen>& seen, double inv_q, double c) {
  double ll = 0;
  for (const auto& s : seen) {
    double pred = 0, slope0 = 0, slope1 = 0, noise = kTdsNoise;
    if (is_ph(pump)) {
      pred = sign_of(pump) * s.o.volume_l * inv_q * (s.b1.w - s.b0.w + c * (s.b1.b - s.b0.b));
      slope0 = s.o.volume_l * inv_q * (s.b0.wd + c * s.b0.bd);
      slope1 = s.o.volume_l * inv_q * (s.b1.wd + c * s.b1.bd);
      noise = kPhNoise;
    } else {
      pred = s.o.volume_l * inv_q * (s.o.after - s.o.before);
      slope0 = slope1 = s.o.volume_l * inv_q;
    }
    if (!(pred > 0)) return -1e9;
    const double r = std::log(s.o.pulse_ms / pred);
    const double var =
        kModelRel * kModelRel + noise * noise * (slope0 * slope0 + slope1 * slope1) / (pred * pred);
    ll -= s.weight * (0.5 * r * r / var + 0.5 * std::log(var));
  }
  return ll;
}

double log_prior(double ratio, double sigma) {
  const double z = std::log(ratio) / sigma;
  return -0.5 * z * z;
}

double log_sum_exp(const std::vector<double>& v) {
  const double top = *std::max_element(v.begin(), v.end());
  double sum = 0;
  for (double x : v) sum += std::exp(x - top);
  return top + std::log(sum);
}

// The typical bottle the prior starts from (mol/L for pH, mg/L for AB).
double typical_strength(Pump pump) {
  switch (pump) {
    case Pump::ph_up: return kPhUpMolPerL;
    case Pump::ph_down: return kPhDownMolPerL;
    default: return kAbMgPerL;
  }
}

double inv_q_prior(Pump pump, double ml_per_s) {
  const double l_per_ms = ml_per_s * 1e-6;
  return 1.0 / (typical_strength(pump) * l_per_ms);
}

// A spread "that many times weaker or stronger at ~2 sigma" as a log sigma.
double sigma_of_spread(double spread) { return std::log(std::max(1.01, spread)) / 2.05; }

// A pump's bottle strength on the grid: multiples `centre * grid_value(i)`
// of the typical bottle, log-normal prior around `centre` with `sigma`. A
// bottle the grower knows is centred on its stated strength, its spread
// wide, on a grid that spans about that (finer steps for a narrow prior).
struct BottlePrior {
  double centre = 1, sigma = 0, span = kStrengthSpan;
  [[nodiscard]] double at(int i, int steps) const { return centre * grid_value(i, steps, span); }
  [[nodiscard]] double log_p(double strength) const { return log_prior(strength / centre, sigma); }
};
BottlePrior bottle_prior(Pump pump, const ResponsePrior& prior, double sigma_unknown,
                         double span_unknown) {
  const auto& known = prior.bottle[index(pump)];
  if (!known) return {1.0, sigma_unknown, span_unknown};
  const double stated = pump == Pump::ab_mix ? known->mg_per_l : known->mol_per_l;
  const double sigma = sigma_of_spread(known->spread);
  // The grid reaches x2 past the statement at least: a label can be wrong by
  // more than the grower thinks, and the doses must still find the truth.
  return {stated / typical_strength(pump), sigma,
          std::min(span_unknown, std::exp(std::max(3.5 * sigma, std::log(2.0))))};
}

}  // namespace

namespace {

// One pH pump's and its partner's doses, split by tank: the current water
// and the water before the last refill (previous_tank).
struct PhHistory {
  std::vector<Seen> own_now, own_before, other_now, other_before;
};
PhHistory ph_history(Pump pump, Pump other, const ResponseState& state, const Forgetting& f) {
  PhHistory h;
  auto split = [&](Pump p, std::vector<Seen>& now, std::vector<Seen>& before) {
    for (const auto& s : seen_of(p, state.doses[index(p)], f)) (s.o.previous_tank ? before : now).push_back(s);
  };
  split(pump, h.own_now, h.own_before);
  split(other, h.other_now, h.other_before);
  return h;
}

}  // namespace

void PumpResponse::init_ph(const ResponseState& state, const ResponsePrior& prior, double sigma,
                           std::vector<double>& log_w) {
  const Pump pump = pump_;
  // Both pH pumps act on the same buffer: what one has shown about it
  // (its likelihood, summed over its own bottle strength) is part of the
  // other's prior. A pH Down after a pH Up overshoot knows the buffer is weak.
  const Pump other_pump = pump == Pump::ph_up ? Pump::ph_down : Pump::ph_up;
  const PhHistory h = ph_history(pump, other_pump, state, prior.forgetting);
  const double inv_q0 = inv_q_prior(pump, prior.ml_per_s[index(pump)]);
  const double other_q0 = inv_q_prior(other_pump, prior.ml_per_s[index(other_pump)]);
  const double s_buffer = 0.85 * sigma;
  const BottlePrior own_bottle = bottle_prior(pump, prior, 0.55 * sigma, kStrengthSpan);
  const BottlePrior other_bottle = bottle_prior(other_pump, prior, 0.55 * sigma, kStrengthSpan);
  constexpr auto kNq = static_cast<std::size_t>(kStrengthSteps), kNc = static_cast<std::size_t>(kBufferSteps);
  auto strength_of = [](const BottlePrior& bp, std::size_t i) {
    return bp.at(static_cast<int>(i), kStrengthSteps);
  };
  auto buffer = [](std::size_t j) { return grid_value(static_cast<int>(j), kBufferSteps, kBufferSpan); };
  // ll[i][j]: log-likelihood of doses at bottle strength i, buffer j.
  auto table = [&](Pump p, const std::vector<Seen>& seen, double q0, const BottlePrior& bp) {
    std::vector<std::vector<double>> ll(kNq, std::vector<double>(kNc, 0.0));
    if (seen.empty()) return ll;
    for (std::size_t i = 0; i < kNq; ++i)
      for (std::size_t j = 0; j < kNc; ++j)
        ll[i][j] = log_likelihood(p, seen, q0 / strength_of(bp, i), buffer(j));
    return ll;
  };
  const auto own_now = table(pump, h.own_now, inv_q0, own_bottle);
  const auto own_before = table(pump, h.own_before, inv_q0, own_bottle);
  const auto other_now = table(other_pump, h.other_now, other_q0, other_bottle);
  const auto other_before = table(other_pump, h.other_before, other_q0, other_bottle);
  const bool refilled = !h.own_before.empty() || !h.other_before.empty();
  // The partner's doses, summed over its bottle strength, as a function of
  // this water's buffer j and the previous water's m (the same bottle).
  auto partner = [&](std::size_t j, std::size_t m) {
    if (h.other_now.empty() && h.other_before.empty()) return 0.0;
    std::vector<double> terms;
    for (std::size_t k = 0; k < kNq; ++k)
      terms.push_back(other_bottle.log_p(strength_of(other_bottle, k)) + other_now[k][j] +
                      other_before[k][m]);
    return log_sum_exp(terms);
  };
  // After a refill the previous water's buffer m is unknown too, near this
  // one's: log c_m ~ N(log c_j, log kRefillBufferSpread). Summed over m.
  std::vector<std::vector<double>> link(kNc, std::vector<double>(kNc, 0.0));
  if (refilled) {
    const double s_refill = std::log(kRefillBufferSpread);
    for (std::size_t j = 0; j < kNc; ++j) {
      std::vector<double> kernel(kNc);
      for (std::size_t m = 0; m < kNc; ++m) kernel[m] = log_prior(buffer(m) / buffer(j), s_refill);
      const double norm = log_sum_exp(kernel);  // the grid's ends cut it off
      for (std::size_t m = 0; m < kNc; ++m) link[j][m] = kernel[m] - norm + partner(j, m);
    }
  }
  for (std::size_t j = 0; j < kNc; ++j) {
    const double c = buffer(j);
    const double shared = refilled ? 0.0 : partner(j, 0);  // else in link
    for (std::size_t i = 0; i < kNq; ++i) {
      double before = 0.0;
      if (refilled) {
        std::vector<double> terms(kNc);
        for (std::size_t m = 0; m < kNc; ++m) terms[m] = link[j][m] + own_before[i][m];
        before = log_sum_exp(terms);
      }
      const double q = strength_of(own_bottle, i);
      points_.push_back({inv_q0 / q, c, 0.0});
      log_w.push_back(own_bottle.log_p(q) + log_prior(c, s_buffer) + shared + before +
                      own_now[i][j]);
    }
  }
}

PumpResponse::PumpResponse(Pump pump, const ResponseState& state, const ResponsePrior& prior)
    : pump_(pump), doses_(static_cast<int>(state.doses[index(pump)].size())) {
  // Spread of the prior: prior.spread times weaker or stronger is ~2 sigma.
  const double sigma = sigma_of_spread(prior.spread);
  std::vector<double> log_w;
  if (is_ph(pump)) {
    init_ph(state, prior, sigma, log_w);
  } else {
    const auto own = seen_of(pump, state.doses[index(pump)], prior.forgetting);
    const double inv_g0 = inv_q_prior(pump, prior.ml_per_s[index(pump)]);
    // One unknown where a pH pump has two (its bottle and the shared
    // buffer): the spread is that of their product, so AB's is narrower.
    // A refill changes nothing here: ppm per ms per litre is the bottle's.
    const BottlePrior bp = bottle_prior(pump, prior, kAbSpreadShare * sigma, kAbSpan);
    for (int i = 0; i < kAbSteps; ++i) {
      const double k = bp.at(i, kAbSteps);
      points_.push_back({inv_g0 / k, 0.0, 0.0});
      log_w.push_back(bp.log_p(k) + log_likelihood(pump, own, inv_g0 / k, 0.0));
    }
  }
  const double norm = log_sum_exp(log_w);
  for (std::size_t i = 0; i < points_.size(); ++i) points_[i].w = std::exp(log_w[i] - norm);
}

PumpResponse::Ends PumpResponse::ends(double from, double to) const {
  Ends e{from, to, {}, {}};
  if (is_ph(pump_)) {
    e.a = basis(from);
    e.b = basis(to);
  }
  return e;
}

double PumpResponse::ms_to(const Point& p, const Ends& e, double volume_l) const {
  const double ms = is_ph(pump_) ? sign_of(pump_) * volume_l * p.inv_q *
                                       (e.b.w - e.a.w + p.c * (e.b.b - e.a.b))
                                 : volume_l * p.inv_q * (e.to - e.from);
  return std::max(0.0, ms);
}

double PumpResponse::quantile_ms(double from, double to, double volume_l, double q) const {
  const Ends e = ends(from, to);
  std::vector<std::pair<double, double>> ms;
  ms.reserve(points_.size());
  for (const auto& p : points_) ms.emplace_back(ms_to(p, e, volume_l), p.w);
  std::sort(ms.begin(), ms.end());
  double acc = 0;
  for (const auto& [m, w] : ms)
    if ((acc += w) >= q) return m;
  return ms.back().first;
}

double PumpResponse::quantile_after(double from, double pulse_ms, double volume_l,
                                    double q) const {
  // P(after <= y) (in the pump's direction) is the weight of the points that
  // need at least pulse_ms to reach y: monotone in y, so bisect.
  const double dir = sign_of(pump_);
  const double span = is_ph(pump_) ? (dir > 0 ? 14.0 - from : from) : 5000.0;
  auto reached = [&](double u) {
    const Ends e = ends(from, from + dir * u);
    double f = 0;
    for (const auto& p : points_)
      if (ms_to(p, e, volume_l) >= pulse_ms) f += p.w;
    return f;
  };
  if (span <= 0 || reached(span) < q) return from + dir * std::max(0.0, span);
  double lo = 0, hi = span;
  for (int i = 0; i < 30; ++i) {  // 14 pH / 2^30: far below a probe's resolution
    const double mid = 0.5 * (lo + hi);
    (reached(mid) >= q ? hi : lo) = mid;
  }
  return from + dir * hi;
}

ShapedDose PumpResponse::predict(double now, double pulse_ms, double volume_l) const {
  ShapedDose d;
  d.pulse_ms = pulse_ms;
  d.predicted = quantile_after(now, pulse_ms, volume_l, 0.5);
  const double lo = quantile_after(now, pulse_ms, volume_l, 0.025);
  const double hi = quantile_after(now, pulse_ms, volume_l, 0.975);
  d.low = std::min(lo, hi);
  d.high = std::max(lo, hi);
  return d;
}

double PumpResponse::crossing_risk(double now, double pulse_ms, double far, double volume_l) const {
  if (sign_of(pump_) * (far - now) <= 0) return 1.0;
  const Ends e = ends(now, far);
  double risk = 0;
  for (const auto& p : points_)
    if (ms_to(p, e, volume_l) < pulse_ms) risk += p.w;
  return risk;
}

ShapedDose PumpResponse::shape(double now, double target, double far, double volume_l,
                               double risk) const {
  const double centre = quantile_ms(now, target, volume_l, 0.5);
  const double safe = quantile_ms(now, far, volume_l, risk);
  ShapedDose d;
  d.far = far;
  d.target = target;
  d.pulse_ms = std::min(centre, safe);
  d.far_edge_limited = safe < centre;
  return d;
}

ResponseSummary PumpResponse::summary(double at, double volume_l) const {
  std::vector<std::pair<double, double>> gains;
  const Basis b = is_ph(pump_) ? basis(at) : Basis{};
  for (const auto& p : points_) {
    const double ms_per_unit = volume_l * p.inv_q * (is_ph(pump_) ? b.wd + p.c * b.bd : 1.0);
    gains.emplace_back(1.0 / ms_per_unit, p.w);
  }
  std::sort(gains.begin(), gains.end());
  auto quantile = [&](double q) {
    double acc = 0;
    for (const auto& [g, w] : gains)
      if ((acc += w) >= q) return g;
    return gains.back().first;
  };
  ResponseSummary s;
  s.doses = doses_;
  s.per_ms = quantile(0.5);
  s.uncertainty_pct = s.per_ms > 0 ? 50.0 * (quantile(0.84) - quantile(0.16)) / s.per_ms : 0.0;
  s.at = at;
  s.volume_l = volume_l;
  return s;
}

}  // namespace hydro::core
