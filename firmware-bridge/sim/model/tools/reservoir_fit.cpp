// Re-derives the Table II calibration in ReservoirParams' defaults: fits the
// buffer totals and the bottles' strong base to the ten pH steps
// (Nelder-Mead, least squares), then the AB solids to the six experiments'
// final TDS. docs/reservoir-model.md describes the method.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <vector>

#include "hydro/reservoir/table2.hpp"

namespace {

using hydro::reservoir::kTable2;
using hydro::reservoir::ReservoirParams;
using hydro::reservoir::Table2Step;
using Point = std::vector<double>;

// x = log(pH Up mol/L), log(pH Down mol/L), AB mmol/L, log(C_i) per buffer group.
ReservoirParams params_from(const Point& x, double ab_solids_mg_per_l) {
  ReservoirParams p;
  p.ph_up.strong_base_mol_per_l = std::exp(x[0]);
  p.ph_down.strong_base_mol_per_l = -std::exp(x[1]);
  p.ab_mix.strong_base_mol_per_l = x[2] * 1e-3;
  p.ab_mix.solids_mg_per_l = ab_solids_mg_per_l;
  for (std::size_t i = 0; i < p.buffers.size(); ++i) p.buffers[i].mol_per_l = std::exp(x[3 + i]);
  return p;
}

double ph_cost(const Point& x) {
  const auto p = params_from(x, ReservoirParams{}.ab_mix.solids_mg_per_l);
  double sum = 0.0;
  for (const auto& s : kTable2) {
    const double e = replay(p, s).ph - s.ph_after;
    sum += e * e;
  }
  return sum;
}

Point nelder_mead(Point start, double (*f)(const Point&), int iterations) {
  const std::size_t n = start.size();
  std::vector<Point> simplex(n + 1, start);
  for (std::size_t i = 0; i < n; ++i) simplex[i + 1][i] += 0.3;
  std::vector<double> value(n + 1);
  for (std::size_t i = 0; i <= n; ++i) value[i] = f(simplex[i]);
  for (int it = 0; it < iterations; ++it) {
    std::vector<std::size_t> order(n + 1);
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return value[a] < value[b]; });
    std::vector<Point> s(n + 1);
    std::vector<double> v(n + 1);
    for (std::size_t i = 0; i <= n; ++i) {
      s[i] = simplex[order[i]];
      v[i] = value[order[i]];
    }
    simplex = s;
    value = v;
    Point centre(n, 0.0);
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = 0; j < n; ++j) centre[j] += simplex[i][j] / static_cast<double>(n);
    const auto along = [&](double t) {
      Point y(n);
      for (std::size_t j = 0; j < n; ++j) y[j] = centre[j] + t * (simplex[n][j] - centre[j]);
      return y;
    };
    const Point reflected = along(-1.0);
    const double fr = f(reflected);
    if (fr < value[0]) {
      const Point expanded = along(-2.0);
      const double fe = f(expanded);
      simplex[n] = fe < fr ? expanded : reflected;
      value[n] = std::min(fe, fr);
    } else if (fr < value[n - 1]) {
      simplex[n] = reflected;
      value[n] = fr;
    } else {
      const Point contracted = along(0.5);
      const double fc = f(contracted);
      if (fc < value[n]) {
        simplex[n] = contracted;
        value[n] = fc;
      } else {
        for (std::size_t i = 1; i <= n; ++i) {
          for (std::size_t j = 0; j < n; ++j) simplex[i][j] = simplex[0][j] + 0.5 * (simplex[i][j] - simplex[0][j]);
          value[i] = f(simplex[i]);
        }
      }
    }
  }
  return simplex[static_cast<std::size_t>(std::min_element(value.begin(), value.end()) - value.begin())];
}

// Whole experiments: TDS is given before the first and after the last step.
double tds_cost(const ReservoirParams& p) {
  double sum = 0.0;
  for (int ex = 1; ex <= 6; ++ex) {
    Table2Step whole{ex, 1, 6.0, 6.0, 0, 0, 0, 0, 0};
    for (const auto& s : kTable2) {
      if (s.experiment != ex) continue;
      if (s.step == 1) whole.tds_before_ppm = s.tds_before_ppm;
      whole.tds_after_ppm = s.tds_after_ppm;
      whole.ph_up_ms += s.ph_up_ms;
      whole.ph_down_ms += s.ph_down_ms;
      whole.ab_mix_ms += s.ab_mix_ms;
    }
    const double e = replay(p, whole).tds_ppm - whole.tds_after_ppm;
    sum += e * e;
  }
  return sum;
}

}  // namespace

int main() {
  const ReservoirParams defaults;
  Point start = {std::log(1.0), std::log(1.0), 0.0};
  for (std::size_t i = 0; i < defaults.buffers.size(); ++i) start.push_back(std::log(2e-3));
  const Point x = nelder_mead(start, ph_cost, 6000);

  double best_solids = 0.0;
  double best_cost = INFINITY;
  for (double solids = 70'000.0; solids <= 100'000.0; solids += 100.0) {
    const double c = tds_cost(params_from(x, solids));
    if (c < best_cost) {
      best_cost = c;
      best_solids = solids;
    }
  }
  const auto p = params_from(x, best_solids);
  std::printf("pH rms %.3f over %zu steps; final TDS rms %.1f ppm over 6 experiments\n",
              std::sqrt(ph_cost(x) / kTable2.size()), kTable2.size(), std::sqrt(best_cost / 6.0));
  std::printf("ph_up %+.4g mol/L, ph_down %+.4g mol/L, ab_mix %+.4g mol/L and %.0f mg/L\n",
              p.ph_up.strong_base_mol_per_l, p.ph_down.strong_base_mol_per_l, p.ab_mix.strong_base_mol_per_l,
              p.ab_mix.solids_mg_per_l);
  for (const auto& b : p.buffers) std::printf("buffer pKa %.2f: %.3g mol/L\n", b.pka, b.mol_per_l);
  return 0;
}
