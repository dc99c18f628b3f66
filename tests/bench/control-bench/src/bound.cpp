// What no policy can do on a run: the structural limit of learning from
// settled readings (docs/performance.md, "What no policy can do").
//
// A settled reading after a pH dose gives one number, the charge the dose
// moved per ms over its path; the reservoir has two unknowns there, the
// bottle's strength and the water's buffer. For every first dose d1 a
// controller may send, a soft-water plant with a weaker bottle (a "twin",
// inside the ranges) reads exactly what this plant reads after d1. If the
// smallest second dose that brings this plant into the band takes every
// such twin more than `overshoot_ph` past the far edge, and no safe first
// dose reaches the band on its own, then any controller that meets the
// overshoot limit on every plant of the ranges needs a third pH dose here.
// The largest safe first dose is the one that keeps the fastest plant of the
// ranges (least buffer, strongest bottle) within the limit: before any dose
// nothing tells it from this one.
#include <algorithm>
#include <cmath>

#include "hydro/bench/bench.hpp"
#include "hydro/reservoir/reservoir.hpp"

namespace hydro::bench {

namespace {

using reservoir::Channel;

// One pH pump's plant: the buffer scale and that pump's bottle strength.
struct Chem {
  double buffer_scale;
  double strength;
};

class PhPath {
 public:
  PhPath(bool acid, double volume_l, double tds_ppm)
      : acid_(acid), volume_l_(volume_l), tds_ppm_(tds_ppm) {}

  // Where a dose of `ms` from `ph` takes the well-mixed bulk.
  [[nodiscard]] double after(const Chem& c, double ph, double ms) const {
    reservoir::Reservoir r(params(c), ph, tds_ppm_, volume_l_);
    r.set_pump(pump(), true);
    r.step(ms / 1000.0);
    return r.ph();
  }
  // The ms that take the bulk from `ph` to `to` (the model's exact dose).
  [[nodiscard]] double ms_to(const Chem& c, double ph, double to) const {
    const auto d = reservoir::Reservoir(params(c), ph, tds_ppm_, volume_l_).dose_to(to, tds_ppm_);
    const double litres = acid_ ? d.ph_up_l : d.ph_down_l;
    return litres / reservoir::ReservoirParams{}.dosing_pump_l_per_h * 3600.0 * 1000.0;
  }
  // `a` is further along the pump's direction than `b`.
  [[nodiscard]] bool beyond(double a, double b) const { return acid_ ? a > b : a < b; }

 private:
  [[nodiscard]] Channel pump() const { return acid_ ? Channel::ph_up : Channel::ph_down; }
  [[nodiscard]] reservoir::ReservoirParams params(const Chem& c) const {
    reservoir::Strengths s;
    s.buffer_scale = c.buffer_scale;
    (acid_ ? s.ph_up_strength : s.ph_down_strength) = c.strength;
    return reservoir::with_strengths({}, s);
  }

  bool acid_;
  double volume_l_, tds_ppm_;
};

// A twin of `plant` after d1 (the same reading x1) whose bulk the dose `d2`
// takes past `limit`; the twins searched are the softest waters first.
bool a_twin_is_overshot(const PhPath& path, const Chem& plant, double x0, double d1, double x1,
                        double d2, double limit, const PlantRanges& ranges) {
  for (double buffer = ranges.buffer_min; buffer <= plant.buffer_scale * 1.0001; buffer *= 1.1) {
    double lo = ranges.bottle_min, hi = ranges.bottle_max;
    if (path.beyond(path.after({buffer, lo}, x0, d1), x1) ||
        path.beyond(x1, path.after({buffer, hi}, x0, d1)))
      continue;  // no bottle in the ranges makes this water read x1
    for (int i = 0; i < 40; ++i) {
      const double mid = std::sqrt(lo * hi);
      (path.beyond(x1, path.after({buffer, mid}, x0, d1)) ? lo : hi) = mid;
    }
    if (path.beyond(path.after({buffer, std::sqrt(lo * hi)}, x1, d2), limit)) return true;
  }
  return false;
}

}  // namespace

bool needs_three_ph_doses(const PlantSpec& plant, const StartSpec& start, const core::Band& band,
                          double overshoot_ph, const PlantRanges& ranges) {
  const bool acid = start.ph < band.ph_min;
  if (!acid && start.ph <= band.ph_max) return false;
  const PhPath path(acid, plant.volume_l, start.tds_ppm);
  const double near = acid ? band.ph_min : band.ph_max;
  const double limit =
      acid ? std::min(14.0, band.ph_max + overshoot_ph) : std::max(0.0, band.ph_min - overshoot_ph);
  const Chem chem{plant.strengths.buffer_scale,
                  acid ? plant.strengths.ph_up_strength : plant.strengths.ph_down_strength};
  const double d1_max = path.ms_to({ranges.buffer_min, ranges.bottle_max}, start.ph, limit);
  if (path.ms_to(chem, start.ph, near) <= d1_max) return false;  // one safe dose can land it
  // Every first dose from 1 ms to the largest safe one, on a 2 ms grid: the
  // twins' overshoot is continuous in d1 and, where this holds, pH units wide.
  for (double d1 = 1; d1 <= d1_max; d1 += 2) {
    const double x1 = path.after(chem, start.ph, d1);
    const double d2 = path.ms_to(chem, x1, near);
    if (!a_twin_is_overshot(path, chem, start.ph, d1, x1, d2, limit, ranges)) return false;
  }
  return true;
}

OracleBound oracle_plus1_bound(const BenchResult& r, const core::Band& band) {
  OracleBound b;
  std::size_t p = 0;
  while (p < r.unavailable.size() && !r.unavailable[p].empty()) ++p;
  if (p == r.results.size()) return b;
  for (std::size_t i = 0; i < r.runs.size(); ++i) {
    if (r.runs[i].previous_tank) continue;
    ++b.runs;
    // The oracle is the plant's and the start's, the same for every policy.
    if (r.results[p][i].oracle_cycles == 1 &&
        needs_three_ph_doses(r.runs[i].plant, r.runs[i].start, band))
      ++b.beyond;
  }
  b.pct = b.runs > 0 ? 100.0 * (b.runs - b.beyond) / b.runs : 100.0;
  return b;
}

}  // namespace hydro::bench
