#include "hydro/reservoir/chemistry.hpp"

#include <cmath>
#include <vector>

namespace hydro::reservoir {

double strong_base_for_ph(double ph, std::span<const BufferSpecies> buffers) {
  const double h = std::pow(10.0, -ph);
  const double kw = std::pow(10.0, -kWaterPkw);
  double anions = kw / h;
  for (const auto& b : buffers) {
    const double ka = std::pow(10.0, -b.pka);
    anions += b.mol_per_l * ka / (ka + h);
  }
  return anions - h;
}

double equilibrium_ph(double cb_mol_per_l, std::span<const BufferSpecies> buffers) {
  // strong_base_for_ph is strictly increasing in pH, with the buffer capacity
  // as its derivative: Newton's method inside a shrinking bisection bracket
  // (a step that would leave the bracket bisects instead). It stops when
  // the step is below 1e-12 pH, in about ten evaluations instead of the 60
  // of plain bisection: this runs for every probe reading of mega-sim and
  // of control-bench. The Ka are computed once per call.
  std::vector<double> ka(buffers.size());
  for (std::size_t i = 0; i < buffers.size(); ++i) ka[i] = std::pow(10.0, -buffers[i].pka);
  const double kw = std::pow(10.0, -kWaterPkw);
  // f(pH) = base needed - cb, and df/dpH = ln 10 * beta.
  const auto eval = [&](double ph, double& slope) {
    const double h = std::pow(10.0, -ph);
    double anions = kw / h;
    double beta = h + kw / h;
    for (std::size_t i = 0; i < buffers.size(); ++i) {
      const double a = ka[i] + h;
      anions += buffers[i].mol_per_l * ka[i] / a;
      beta += buffers[i].mol_per_l * ka[i] * h / (a * a);
    }
    slope = std::log(10.0) * beta;
    return anions - h - cb_mol_per_l;
  };
  double lo = kMinPh;
  double hi = kMaxPh;
  double slope = 0.0;
  if (eval(lo, slope) >= 0.0) return lo;
  if (eval(hi, slope) <= 0.0) return hi;
  double ph = 0.5 * (lo + hi);
  for (int i = 0; i < 200; ++i) {
    const double f = eval(ph, slope);
    if (f == 0.0) return ph;
    (f < 0.0 ? lo : hi) = ph;
    double next = ph - f / slope;
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    const bool done = std::abs(next - ph) < 1e-12 || hi - lo < 1e-12;
    ph = next;
    if (done) break;
  }
  return ph;
}

double buffer_capacity(double ph, std::span<const BufferSpecies> buffers) {
  const double h = std::pow(10.0, -ph);
  const double kw = std::pow(10.0, -kWaterPkw);
  double beta = h + kw / h;
  for (const auto& b : buffers) {
    const double ka = std::pow(10.0, -b.pka);
    beta += b.mol_per_l * ka * h / ((ka + h) * (ka + h));
  }
  return std::log(10.0) * beta;
}

}  // namespace hydro::reservoir
