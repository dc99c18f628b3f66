#pragma once
// A crop cycle on top of the Table II reservoir (docs/reservoir-model.md,
// "A crop cycle"): the plants' water and ion uptake, the day/night water
// temperature, finite bottles and an ageing probe. Pure functions of the
// simulated time since the start (the Reservoir adds up its step(dt_s));
// sim time 0 is lights-on of day 0. Every default leaves the calibrated
// reservoir exactly as it was.
#include <array>
#include <cstdint>
#include <optional>
#include <vector>

namespace hydro::reservoir {

inline constexpr double kSecondsPerDay = 86'400.0;
// CO2(aq) in equilibrium with air: Henry's constant 0.034 mol/(L atm) at
// 25 degC times 420 ppm of CO2.
inline constexpr double kCo2AirMolPerL = 0.034 * 420e-6;

// The plants: water and ion uptake, growing along a logistic curve and
// shaped by the light period.
struct Crop {
  double water_l_per_day = 0.0;    // daily mean at full size (on top of ReservoirParams::uptake_l_per_h)
  double base_mmol_per_day = 0.0;  // OH-/HCO3- released by nitrate uptake at full size; < 0: H+ (ammonium)
  double uptake_ratio = 1.0;       // TDS of what the plants take up / bulk TDS; < 1: TDS rises as they drink
  double growth_days = 0.0;        // logistic size over this many days; 0: full size throughout
  double seedling_size = 0.1;      // size at day 0 (with growth_days > 0); the size at growth_days is 1 - this
  double light_hours = 24.0;       // lights on from sim time 0 each day; 24: no day/night shape
  double night_rate = 0.2;         // night uptake / day uptake
};
// Size relative to full: seedling_size at day 0, 1/2 at growth_days/2.
[[nodiscard]] double crop_size(const Crop& crop, double t_s);
// Uptake rate now / daily mean: 24 / (L + q (24 - L)) by day, q times that at night.
[[nodiscard]] double light_factor(const Crop& crop, double t_s);
// What the crop takes over [t_s, t_s + dt_s): litres of water, mol of base (< 0: acid).
[[nodiscard]] double crop_water_l(const Crop& crop, double t_s, double dt_s);
[[nodiscard]] double crop_base_mol(const Crop& crop, double t_s, double dt_s);

// Temperature of the water and what it moves. Off, it moves only the TDS
// reading's compensation and the thermometer, as before the crop model.
struct Thermal {
  bool enabled = false;
  double swing_c = 0.0;  // amplitude of a 24 h sine about the mean: warmest 9 h after lights on
  // dpKa/dT per Table II group (organic acids, carbonic, phosphate, ammonium)
  // and for the supply water's carbonate (docs/reservoir-model.md).
  std::vector<double> dpka_per_c = {0.0, -0.006, -0.0028, -0.031};
  double carbonate_dpka_per_c = -0.006;
  // The solution's EC rises this much per degC; the SEN0244 formula assumes 0.02.
  double ec_per_c = 0.019;
};
[[nodiscard]] double water_temperature_c(const Thermal& thermal, double mean_c, double t_s);
// A glass electrode's slope is (RT ln10)/F: proportional to the absolute temperature.
[[nodiscard]] double nernst_factor(double temperature_c);

// A probe that ages: its offset and slope drift, the TDS cell fouls, and
// now and then the reading spikes (deterministic from the seed).
struct ProbeAgeing {
  double ph_offset_per_day = 0.0;          // reading moves by this, pH per day
  double ph_slope_loss_pct_per_day = 0.0;  // % of Nernst lost per day ...
  double ph_slope_floor_pct = 80.0;        // ... down to this
  double tds_gain_loss_pct_per_day = 0.0;  // TDS reading low by this % per day
  double spikes_per_day = 0.0;
  double spike_ph = 0.0;  // size of a spike (either sign)
  double spike_s = 10.0;  // how long one lasts
  std::uint64_t seed = 1;
};
struct ProbeErrors {
  double ph_offset = 0.0;    // added to the reading
  double ph_slope = 1.0;     // x the slope
  double tds_gain = 1.0;     // x the TDS the cell sees
  double ph_spike = 0.0;     // added to the reading now
};
[[nodiscard]] ProbeErrors probe_errors(const ProbeAgeing& ageing, double t_s);

struct GrowParams {
  // nullopt: ReservoirParams::uptake_l_per_h takes solution at bulk
  // composition (the calibrated default). A crop takes water, and solids at
  // uptake_ratio x bulk; the other ions' imbalance is its base flux.
  std::optional<Crop> crop;
  Thermal thermal;
  // First-order CO2 exchange of the supply water's carbonate with the air
  // (with FreshWater::alkalinity_meq_per_l): an aerated reservoir.
  double co2_exchange_per_h = 0.5;
  // mL in each dosing bottle (ph_up, ph_down, ab_mix); nullopt: never runs dry.
  std::array<std::optional<double>, 3> bottle_ml{};
  ProbeAgeing probe;  // applied by the owner of the sensors (sim::Plant)
};

}  // namespace hydro::reservoir
