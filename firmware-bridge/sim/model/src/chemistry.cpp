#include "hydro/reservoir/chemistry.hpp"

#include <cmath>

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
  // strong_base_for_ph is strictly increasing in pH: bisect. 60 halvings of a
  // 16-pH interval leave an error far below anything a probe resolves.
  double lo = kMinPh;
  double hi = kMaxPh;
  if (cb_mol_per_l <= strong_base_for_ph(lo, buffers)) return lo;
  if (cb_mol_per_l >= strong_base_for_ph(hi, buffers)) return hi;
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (strong_base_for_ph(mid, buffers) < cb_mol_per_l) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  return 0.5 * (lo + hi);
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
