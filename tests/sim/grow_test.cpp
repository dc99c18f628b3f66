// The crop-cycle terms of the reservoir model (grow.hpp), each against a
// value computed by hand from its equation in docs/reservoir-model.md.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "hydro/reservoir/chemistry.hpp"
#include "hydro/reservoir/grow.hpp"
#include "hydro/reservoir/reservoir.hpp"

namespace hydro::reservoir {
namespace {

constexpr double kHour = 3600.0;

// A tank with nothing but what the test names: no losses, no buffer.
ReservoirParams bare() {
  ReservoirParams p;
  p.evaporation_l_per_h = 0.0;
  p.uptake_l_per_h = 0.0;
  p.buffers = {};
  p.grow.thermal.dpka_per_c = {};
  return p;
}

TEST(Crop, LogisticSizeAndLightPeriod) {
  Crop c;
  c.growth_days = 30;
  c.seedling_size = 0.1;
  EXPECT_NEAR(crop_size(c, 0), 0.1, 1e-12);
  EXPECT_NEAR(crop_size(c, 15 * kSecondsPerDay), 0.5, 1e-12);
  EXPECT_NEAR(crop_size(c, 30 * kSecondsPerDay), 0.9, 1e-12);
  c.growth_days = 0;
  EXPECT_EQ(crop_size(c, 7 * kSecondsPerDay), 1.0) << "no growth: full size";
  // 16 h light, night at a quarter: by day 24 / (16 + 0.25 * 8) = 4/3, at night 1/3.
  c.light_hours = 16;
  c.night_rate = 0.25;
  EXPECT_NEAR(light_factor(c, 1 * kHour), 4.0 / 3.0, 1e-12);
  EXPECT_NEAR(light_factor(c, 20 * kHour), 1.0 / 3.0, 1e-12);
  EXPECT_NEAR(light_factor(c, (24 + 15.9) * kHour), 4.0 / 3.0, 1e-12) << "the next day";
  // The daily mean is the stated rate: 16 h x 4/3 + 8 h x 1/3 = 24 h.
  EXPECT_NEAR(16 * light_factor(c, kHour) + 8 * light_factor(c, 20 * kHour), 24.0, 1e-12);
}

TEST(Crop, DrinksByDayAndTakesSolidsAtTheRatio) {
  auto p = bare();
  Crop c;
  c.water_l_per_day = 2.0;
  c.light_hours = 16;
  c.night_rate = 0.25;
  c.uptake_ratio = 0.5;
  p.grow.crop = c;
  Reservoir r(p, 7.0, 1000.0, 20.0);
  // One hour of daylight: 2 L/day x 4/3 / 24 = 1/9 L, taking 0.5 x 1000 mg/L of it.
  r.step(kHour);
  const double drunk_l = 2.0 * 4.0 / 3.0 / 24.0;
  EXPECT_NEAR(r.volume_l(), 20.0 - drunk_l, 1e-12);
  EXPECT_NEAR(r.tds_ppm(), (20'000.0 - 500.0 * drunk_l) / (20.0 - drunk_l), 1e-9) << "TDS rises: R < 1";
  EXPECT_NEAR(r.ph(), 7.0, 1e-9) << "water and solids alone move no charge";
  EXPECT_NEAR(r.time_s(), kHour, 1e-12);
}

TEST(Crop, NitrateUptakeReleasesBaseThroughTheBuffer) {
  auto p = bare();
  p.buffers = {{7.0, 0.01}};  // 10 mmol/L at pKa 7
  p.grow.thermal.dpka_per_c = {0.0};
  Crop c;
  c.base_mmol_per_day = 480.0;  // 20 mmol an hour
  p.grow.crop = c;
  Reservoir r(p, 7.0, 0.0, 20.0);
  r.step(kHour);
  // 20 mmol in 20 L: A-/HA from 5/5 to 6/4 mmol/L, pH 7 + log10(1.5).
  EXPECT_NEAR(r.ph(), 7.0 + std::log10(1.5), 1e-4);
  c.base_mmol_per_day = -480.0;  // ammonium
  auto pa = p;
  pa.grow.crop = c;
  Reservoir a(pa, 7.0, 0.0, 20.0);
  a.step(kHour);
  EXPECT_NEAR(a.ph(), 7.0 - std::log10(1.5), 1e-4);
}

TEST(Supply, TopUpsCarryTheirOwnBicarbonate) {
  auto p = bare();
  p.fresh_water.ph = 7.2;
  p.fresh_water.alkalinity_meq_per_l = 2.0;
  p.grow.co2_exchange_per_h = 0.0;
  // The tank is filled with that water: carbonate C = 2 mM x (1 + 10^(6.35 - 7.2)) = 2.2825 mM.
  const double c_mol = 2e-3 * (1.0 + std::pow(10.0, 6.35 - 7.2));
  Reservoir r(p, 6.35, 0.0, 10.0);  // acidified to the pKa: base C/2
  EXPECT_NEAR(r.ph(), 6.35, 1e-9);
  r.set_pump(Channel::water, true);
  r.step(100.0);  // 360 L/h x 100 s = 10 L of supply water
  r.set_pump(Channel::water, false);
  EXPECT_NEAR(r.volume_l(), 20.0, 1e-9);
  // Base (C/2 x 10 + 2 mM x 10) / 20 L = 1.5706 mM against C: pH 6.35 + log10(b / (C - b)).
  const double b = (c_mol / 2.0 + 2e-3) / 2.0;
  EXPECT_NEAR(r.ph(), 6.35 + std::log10(b / (c_mol - b)), 0.005);
  EXPECT_NEAR(r.ph(), 6.694, 0.005);
}

TEST(Supply, Co2RelaxesTowardsTheAir) {
  auto p = bare();
  p.fresh_water.ph = 7.2;
  p.fresh_water.alkalinity_meq_per_l = 2.0;
  p.grow.co2_exchange_per_h = 1.0;
  const double c_mol = 2e-3 * (1.0 + std::pow(10.0, 6.35 - 7.2));
  Reservoir r(p, 5.35, 0.0, 20.0);
  const double base = strong_base_for_ph(5.35, std::vector<BufferSpecies>{{6.35, c_mol}});
  // One step of an hour: CO2(aq) = C / (1 + 10^-1) loses (1 - 1/e) of its excess over the air's.
  r.step(kHour);
  const double c_after = c_mol - (c_mol / 1.1 - kCo2AirMolPerL) * (1.0 - std::exp(-1.0));
  EXPECT_NEAR(r.ph(), equilibrium_ph(base, std::vector<BufferSpecies>{{6.35, c_after}}), 1e-9);
  EXPECT_GT(r.ph(), 5.35 + 0.3) << "degassing takes acid out";
}

TEST(Thermal, DiurnalSwingNernstAndPka) {
  Thermal t;
  t.enabled = true;
  t.swing_c = 4.0;
  EXPECT_NEAR(water_temperature_c(t, 22.0, 9 * kHour), 26.0, 1e-12) << "warmest 9 h after lights on";
  EXPECT_NEAR(water_temperature_c(t, 22.0, 21 * kHour), 18.0, 1e-12);
  EXPECT_NEAR(water_temperature_c(t, 22.0, 3 * kHour), 22.0, 1e-12);
  EXPECT_NEAR(nernst_factor(35.0), 308.15 / 298.15, 1e-15);
  // The carbonate group at 15 degC: pKa 6.35 - 0.006 x (15 - 25) = 6.41.
  auto p = bare();
  p.buffers = {{6.35, 0.01}};
  p.grow.thermal.enabled = true;
  p.grow.thermal.dpka_per_c = {-0.006};
  Reservoir r(p, 6.35, 0.0, 20.0);
  r.set_temperature_c(15.0);
  EXPECT_NEAR(r.ph(), 6.41, 0.002);
  EXPECT_NEAR(r.probe_ph(), 6.41, 0.002) << "the probe's water is at the same temperature";
  // Off, the temperature leaves the chemistry alone.
  p.grow.thermal.enabled = false;
  Reservoir off(p, 6.35, 0.0, 20.0);
  off.set_temperature_c(15.0);
  EXPECT_NEAR(off.ph(), 6.35, 1e-9);
}

TEST(Bottles, RunDryAndRefill) {
  auto p = bare();
  p.grow.bottle_ml[0] = 10.0;  // ph_up
  Reservoir r(p, 6.0, 0.0, 20.0);
  r.set_pump(Channel::ph_up, true);
  r.step(1.0);  // 55.6 mL of pump time, 10 mL in the bottle
  r.set_pump(Channel::ph_up, false);
  EXPECT_NEAR(r.delivered_l(Channel::ph_up), 0.010, 1e-12);
  EXPECT_EQ(r.bottle_ml(Channel::ph_up), 0.0);
  EXPECT_TRUE(r.bottle_dry(Channel::ph_up));
  EXPECT_FALSE(r.bottle_dry(Channel::ph_down));
  EXPECT_FALSE(r.bottle_ml(Channel::ph_down)) << "no size: endless";
  const double ph = r.ph();
  r.set_pump(Channel::ph_up, true);
  r.step(1.0);
  EXPECT_EQ(r.ph(), ph) << "a dry bottle delivers nothing";
  r.refill_bottle(Channel::ph_up, 500.0);
  r.step(0.18);  // 10 mL
  EXPECT_NEAR(*r.bottle_ml(Channel::ph_up), 490.0, 1e-9);
  EXPECT_THROW(r.refill_bottle(Channel::water, 1.0), std::invalid_argument);
  EXPECT_THROW(r.refill_bottle(Channel::ph_up, -1.0), std::invalid_argument);
}

TEST(Probe, AgeingDriftsSlopeFoulsAndSpikes) {
  ProbeAgeing a;
  a.ph_offset_per_day = 0.01;
  a.ph_slope_loss_pct_per_day = 0.5;
  a.ph_slope_floor_pct = 90.0;
  a.tds_gain_loss_pct_per_day = 0.2;
  const auto day10 = probe_errors(a, 10 * kSecondsPerDay);
  EXPECT_NEAR(day10.ph_offset, 0.1, 1e-12);
  EXPECT_NEAR(day10.ph_slope, 0.95, 1e-12);
  EXPECT_NEAR(day10.tds_gain, 0.98, 1e-12);
  EXPECT_NEAR(probe_errors(a, 40 * kSecondsPerDay).ph_slope, 0.90, 1e-12) << "down to the floor";
  EXPECT_EQ(probe_errors(ProbeAgeing{}, 1e7).ph_spike, 0.0);
  // 50 spikes a day of 10 s: over 20 days about 1000 slots spike, the same for the same seed.
  a.spikes_per_day = 50;
  a.spike_ph = 0.5;
  auto count = [](const ProbeAgeing& x) {
    int n = 0;
    for (double t = 0; t < 20 * kSecondsPerDay; t += x.spike_s) n += probe_errors(x, t + 1).ph_spike != 0.0;
    return n;
  };
  const int n = count(a);
  EXPECT_NEAR(n, 1000, 100);
  EXPECT_EQ(count(a), n);
  auto b = a;
  b.seed = 2;
  EXPECT_NE(count(b), n);
  for (double t = 0; t < kSecondsPerDay; t += a.spike_s) {
    const double spike = probe_errors(a, t).ph_spike;
    EXPECT_TRUE(spike == 0.0 || std::abs(spike) == 0.5) << spike;
  }
}

TEST(Refill, DumpsAndFillsAfresh) {
  ReservoirParams p;
  Crop c;
  c.base_mmol_per_day = 200;
  p.grow.crop = c;
  Reservoir r(p, 6.0, 1200.0, 20.0);
  const Reservoir fresh = r;
  for (int i = 0; i < 24; ++i) r.step(kHour);
  EXPECT_GT(r.ph(), 6.5);
  r.refill(6.0, 1200.0, 20.0);
  EXPECT_NEAR(r.ph(), 6.0, 1e-9);
  EXPECT_NEAR(r.tds_ppm(), 1200.0, 1e-9);
  EXPECT_NEAR(r.volume_l(), 20.0, 1e-12);
  EXPECT_NEAR(r.dose_to(5.0, 0).ph_down_l, fresh.dose_to(5.0, 0).ph_down_l, 1e-12) << "the same buffer again";
  EXPECT_THROW(r.refill(6.0, 1200.0, 99.0), std::invalid_argument);
  EXPECT_NEAR(r.volume_l(), 20.0, 1e-12) << "a bad refill changes nothing";
}

TEST(Grow, DefaultsAreTheCalibratedPlant) {
  // Every step of the calibrated plant with the grow terms compiled in but
  // off is what it was: the first-tank figures depend on it.
  const GrowParams g;
  EXPECT_FALSE(g.crop);
  EXPECT_FALSE(g.thermal.enabled);
  for (const auto& ml : g.bottle_ml) EXPECT_FALSE(ml);
  const auto e = probe_errors(g.probe, 30 * kSecondsPerDay);
  EXPECT_EQ(e.ph_offset, 0.0);
  EXPECT_EQ(e.ph_slope, 1.0);
  EXPECT_EQ(e.tds_gain, 1.0);
  EXPECT_EQ(water_temperature_c(g.thermal, 23.0, 5 * kHour), 23.0);
}

TEST(Grow, RejectsParametersThatMeanNothing) {
  auto bad = [](auto change) {
    ReservoirParams p;
    change(p);
    EXPECT_THROW(Reservoir(p, 6.0, 1000.0, 20.0), std::invalid_argument);
  };
  bad([](ReservoirParams& p) { p.fresh_water.alkalinity_meq_per_l = -1.0; });
  bad([](ReservoirParams& p) { p.grow.crop = Crop{.water_l_per_day = -1.0}; });
  bad([](ReservoirParams& p) { p.grow.crop = Crop{.uptake_ratio = NAN}; });
  bad([](ReservoirParams& p) { p.grow.crop = Crop{.light_hours = 0.0}; });
  bad([](ReservoirParams& p) {
    p.grow.thermal.enabled = true;
    p.grow.thermal.dpka_per_c = {0.0};
  });
  bad([](ReservoirParams& p) { p.grow.bottle_ml[1] = -5.0; });
}

}  // namespace
}  // namespace hydro::reservoir
