#include "hydro/reservoir/grow.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace hydro::reservoir {

namespace {

double hour_of_day(double t_s) {
  const double h = std::fmod(t_s / 3600.0, 24.0);
  return h < 0.0 ? h + 24.0 : h;
}

// SplitMix64: a stateless hash, so a spike at time t does not depend on
// how the owner stepped the model before it.
std::uint64_t mix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

double unit(std::uint64_t x) { return static_cast<double>(x >> 11) * 0x1.0p-53; }

}  // namespace

double crop_size(const Crop& crop, double t_s) {
  if (crop.growth_days <= 0.0) return 1.0;
  // s(d) = 1 / (1 + e^(-k (d - D/2))) with s(0) = seedling_size.
  const double mid = crop.growth_days / 2.0;
  const double k = std::log(1.0 / crop.seedling_size - 1.0) / mid;
  return 1.0 / (1.0 + std::exp(-k * (t_s / kSecondsPerDay - mid)));
}

double light_factor(const Crop& crop, double t_s) {
  if (crop.light_hours >= 24.0) return 1.0;
  const double day = 24.0 / (crop.light_hours + crop.night_rate * (24.0 - crop.light_hours));
  return hour_of_day(t_s) < crop.light_hours ? day : crop.night_rate * day;
}

double crop_water_l(const Crop& crop, double t_s, double dt_s) {
  return crop.water_l_per_day * crop_size(crop, t_s) * light_factor(crop, t_s) * dt_s / kSecondsPerDay;
}

double crop_base_mol(const Crop& crop, double t_s, double dt_s) {
  return crop.base_mmol_per_day * 1e-3 * crop_size(crop, t_s) * light_factor(crop, t_s) * dt_s / kSecondsPerDay;
}

double water_temperature_c(const Thermal& thermal, double mean_c, double t_s) {
  if (thermal.swing_c == 0.0) return mean_c;
  return mean_c + thermal.swing_c * std::sin(2.0 * std::numbers::pi * (hour_of_day(t_s) - 3.0) / 24.0);
}

double nernst_factor(double temperature_c) { return (temperature_c + 273.15) / 298.15; }

ProbeErrors probe_errors(const ProbeAgeing& a, double t_s) {
  const double days = t_s / kSecondsPerDay;
  ProbeErrors e;
  e.ph_offset = a.ph_offset_per_day * days;
  e.ph_slope = std::max(a.ph_slope_floor_pct / 100.0, 1.0 - a.ph_slope_loss_pct_per_day / 100.0 * days);
  e.tds_gain = std::max(0.0, 1.0 - a.tds_gain_loss_pct_per_day / 100.0 * days);
  if (a.spikes_per_day > 0.0 && a.spike_s > 0.0) {
    const auto slot = static_cast<std::uint64_t>(std::max(0.0, t_s / a.spike_s));
    const std::uint64_t h = mix(a.seed ^ mix(slot));
    if (unit(h) < a.spikes_per_day * a.spike_s / kSecondsPerDay) e.ph_spike = (h & 1U) ? a.spike_ph : -a.spike_ph;
  }
  return e;
}

}  // namespace hydro::reservoir
