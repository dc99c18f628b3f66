#pragma once
// The calibrated titration reservoir (hydro::reservoir, firmware-bridge/sim/model)
// as a rig plant, with its sensors as mega-sim wires them: what the
// controller sees is the lagged probe through the SEN0161/SEN0244 curves and
// the 10-bit ADC, with optional noise and probe offset.
#include <hydro/reservoir/reservoir.hpp>
#include <hydro/reservoir/sensors.hpp>

#include <algorithm>
#include <cmath>

#include "rig.hpp"

namespace hydro::core::testing {

// One plant variation (docs: issue 8's benchmark plants).
struct PlantVariation {
  double buffer = 1, ph_up = 1, ph_down = 1, ab = 1;  // x the calibrated values
  double volume_l = 20;
  double mix_tau_s = 10;
  double adc_noise_mv = 0;
  double ph_offset = 0;  // probe error (pH)
};

struct ReservoirPlant {
  static reservoir::ReservoirParams params(const PlantVariation& v) {
    reservoir::ReservoirParams p;
    for (auto& b : p.buffers) b.mol_per_l *= v.buffer;
    p.ph_up.strong_base_mol_per_l *= v.ph_up;
    p.ph_down.strong_base_mol_per_l *= v.ph_down;
    p.ab_mix.solids_mg_per_l *= v.ab;
    p.mix_tau_s = v.mix_tau_s;
    return p;
  }
  ReservoirPlant() : ReservoirPlant(PlantVariation{}, 6.0, 1200) {}
  ReservoirPlant(const PlantVariation& v, double ph, double tds_ppm)
      : variation(v), r(params(v), ph, tds_ppm, v.volume_l), noise(7) {
    sensors.ph_offset = -v.ph_offset;  // the probe reads ph + offset
    sensors.adc_noise_mv = v.adc_noise_mv;
  }

  void run(Pump p, int ms) {
    const auto pump = channel(p);
    r.set_pump(pump, true);
    r.step(ms / 1000.0);
    r.set_pump(pump, false);
  }
  void mix(double dt_s) { r.step(dt_s); }
  static int adc(double mv) {
    return std::clamp(static_cast<int>(std::lround(mv * 1024.0 / reservoir::kVccMv)), 0, 1023);
  }
  RawSample sample() {
    RawSample s;
    s.ph_adc = adc(reservoir::ph_probe_mv(r.probe_ph(), sensors.ph_offset) +
                   noise.gaussian(sensors.adc_noise_mv));
    s.tds_adc = adc(reservoir::tds_probe_mv(r.probe_tds_ppm(), 25.0) +
                    noise.gaussian(sensors.adc_noise_mv));
    s.temp_adc = adc(reservoir::temperature_mv(25.0, sensors));
    if (const auto echo = reservoir::sonar_echo_us(r.volume_l(), sensors))
      s.echo_us = static_cast<int>(std::lround(*echo));
    return s;
  }

  PlantVariation variation;
  reservoir::Reservoir r;
  reservoir::SensorParams sensors;
  reservoir::Noise noise;
};

}  // namespace hydro::core::testing
