#include "hydro/reservoir/sensors.hpp"

#include <algorithm>
#include <cmath>

namespace hydro::reservoir {

namespace {

double clamp_rails(double mv) { return std::clamp(mv, 0.0, kVccMv); }

double tds_compensation(double temperature_c) { return 1.0 + 0.02 * (temperature_c - 25.0); }

double tds_cubic(double vc) { return (133.42 * vc * vc * vc - 255.86 * vc * vc + 857.39 * vc) * 0.5; }

}  // namespace

double ph_probe_mv(double ph, double ph_offset) { return clamp_rails((ph - ph_offset) / 3.5 * 1000.0); }

double ph_from_probe_mv(double mv, double ph_offset) { return 3.5 * mv / 1000.0 + ph_offset; }

double tds_from_probe_mv(double mv, double temperature_c) {
  return tds_cubic(mv / 1000.0 / tds_compensation(temperature_c));
}

double tds_probe_mv(double tds_ppm, double temperature_c) {
  // Bisection on the compensated voltage over the whole ADC range.
  double lo = 0.0;
  double hi = kVccMv / 1000.0 / tds_compensation(temperature_c);
  if (tds_ppm <= 0.0) return 0.0;
  if (tds_ppm >= tds_cubic(hi)) return kVccMv;
  for (int i = 0; i < 50; ++i) {
    const double mid = 0.5 * (lo + hi);
    (tds_cubic(mid) < tds_ppm ? lo : hi) = mid;
  }
  return clamp_rails(0.5 * (lo + hi) * tds_compensation(temperature_c) * 1000.0);
}

double temperature_mv(double temperature_c, const SensorParams& params) {
  return clamp_rails(temperature_c * params.temperature_mv_per_c);
}

double water_level_cm(double volume_l, const SensorParams& params) {
  return volume_l * 1000.0 / params.tank_area_cm2;
}

std::optional<double> sonar_echo_us(double volume_l, const SensorParams& params) {
  const double distance_cm = std::max(params.sonar_height_cm - water_level_cm(volume_l, params), kSonarMinRangeCm);
  if (distance_cm > kSonarMaxRangeCm) return std::nullopt;
  return distance_cm * kSonarUsPerCm;
}

double volume_for_echo_us(double echo_us, const SensorParams& params) {
  return (params.sonar_height_cm - echo_us / kSonarUsPerCm) * params.tank_area_cm2 / 1000.0;
}

double Noise::gaussian(double sigma) {
  if (sigma <= 0.0) return 0.0;
  return sigma * unit_(rng_);
}

}  // namespace hydro::reservoir
