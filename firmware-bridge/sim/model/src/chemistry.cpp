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
  // strong_base_for_ph is strictly increasing in pH: bisect. 60 halvings of a
  // 16-pH interval leave an error far below anything a probe resolves. The
  // Ka are computed once, not per halving (same arithmetic, same result):
  // this runs for every probe reading of mega-sim and of control-bench.
  std::vector<double> ka(buffers.size());
  for (std::size_t i = 0; i < buffers.size(); ++i) ka[i] = std::pow(10.0, -buffers[i].pka);
  const double kw = std::pow(10.0, -kWaterPkw);
  const auto base_for = [&](double ph) {
    const double h = std::pow(10.0, -ph);
    double anions = kw / h;
    for (std::size_t i = 0; i < buffers.size(); ++i) anions += buffers[i].mol_per_l * ka[i] / (ka[i] + h);
    return anions - h;
  };
  double lo = kMinPh;
  double hi = kMaxPh;
  if (cb_mol_per_l <= base_for(lo)) return lo;
  if (cb_mol_per_l >= base_for(hi)) return hi;
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (base_for(mid) < cb_mol_per_l) {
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
