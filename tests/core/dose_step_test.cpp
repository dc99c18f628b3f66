// The step a dose makes is not a probe fault: the real Controller with the
// real FIS on the calibrated reservoir model (hydro::reservoir), on a
// virtual clock. A large dose moves the bulk further than the spike limit
// within seconds; the channel it moves expects that (docs/control.md,
// "Filter and plausibility"), and still faults on a probe that jumps while
// no dose is in flight.
#include <string>

#include "real_fis.hpp"
#include "reservoir_plant.hpp"

namespace hydro::core {
namespace {

using namespace hydro::core::testing;

// The reservoir, whose TDS probe can jump by `tds_jump_mv` for good (a
// fouled or cracked probe): the bulk does not change, the reading does.
struct JumpyPlant : ReservoirPlant {
  using ReservoirPlant::ReservoirPlant;
  double tds_jump_mv = 0;
  RawSample sample() {
    RawSample s = ReservoirPlant::sample();
    if (tds_jump_mv != 0 && s.tds_adc) *s.tds_adc = adc(reservoir::tds_probe_mv(r.probe_tds_ppm(), 25.0) + tds_jump_mv);
    return s;
  }
};

ControllerConfig shipped() {
  ControllerConfig c;  // the shipped defaults: adaptive dosing, 60 s mixing
  c.control.adaptive = true;
  return c;
}
ControllerConfig paper() {
  ControllerConfig c;
  c.control.adaptive = false;
  return c;
}

std::string alarms(const BasicRig<JumpyPlant>& rig) {
  std::string s;
  for (const auto& a : rig.raised) s += a.code + ": " + a.message + "; ";
  return s;
}

TEST(DoseStep, LargeDosesRaiseNoSensorAlarm) {
  // Each dose moves the bulk by more than the spike limit (TDS 300 ppm, pH
  // 1.0) within a few readings; before the step was expected, every one of
  // these raised sensor_tds or sensor_ph.
  struct Case {
    const char* what;
    ControllerConfig cfg;
    FisFunction fis;
    PlantVariation plant;
    double ph, tds_ppm;
  };
  const Case cases[] = {
      {"adaptive, pH Down from pH 9 and AB from 100 ppm", shipped(), real_fis(),
       {.adc_noise_mv = 3}, 9.0, 100},
      {"paper, AB from 100 ppm", paper(), paper_fis(), {.adc_noise_mv = 3}, 6.0, 100},
      {"paper, fast mixing, AB from 100 ppm", paper(), paper_fis(),
       {.mix_tau_s = 5, .adc_noise_mv = 3}, 6.0, 100},
  };
  for (const auto& c : cases) {
    BasicRig<JumpyPlant> rig(c.cfg, {}, c.fis);
    rig.plant = JumpyPlant(c.plant, c.ph, c.tds_ppm);
    rig.start();
    rig.run_s(1800);
    EXPECT_FALSE(rig.alarm_raised("sensor_tds")) << c.what << ": " << alarms(rig);
    EXPECT_FALSE(rig.alarm_raised("sensor_ph")) << c.what << ": " << alarms(rig);
    EXPECT_FALSE(rig.pulses.empty()) << c.what;
    const Band& b = c.cfg.control.band;
    EXPECT_GE(rig.plant.r.tds_ppm(), b.tds_min_ppm) << c.what << ": " << alarms(rig);
    EXPECT_GE(rig.plant.r.ph(), b.ph_min) << c.what << ": " << alarms(rig);
  }
}

TEST(DoseStep, AProbeJumpWhileNoDoseIsInFlightStillFaults) {
  // In band and idle, long after the last dose: the TDS probe reads ~500 ppm
  // more (400 mV) for good. That is a spike fault (then relearnt), as ever.
  BasicRig<JumpyPlant> rig(shipped(), {}, real_fis());
  rig.plant = JumpyPlant({.adc_noise_mv = 3}, 6.0, 100);
  rig.start();
  rig.run_s(1800);
  ASSERT_FALSE(rig.alarm_raised("sensor_tds")) << alarms(rig);
  ASSERT_EQ(rig.c.state(), CycleState::idle);
  rig.plant.tds_jump_mv = 400;
  ASSERT_TRUE(rig.run_until([&] { return rig.alarm_raised("sensor_tds"); }, 30)) << alarms(rig);
  EXPECT_EQ(rig.c.status(rig.now).sensors[index(Sensor::tds)].fault, SensorFault::spike);
}

TEST(DoseStep, AJumpAgainstTheDoseStillFaults) {
  // An AB dose is mixing (TDS can only rise) and the probe drops by ~500 ppm (800 mV):
  // a spike fault, the dose notwithstanding.
  BasicRig<JumpyPlant> rig(shipped(), {}, real_fis());
  rig.plant = JumpyPlant({.adc_noise_mv = 3}, 6.0, 1000);
  rig.start();
  ASSERT_TRUE(rig.run_until([&] { return !rig.pulses_of(Pump::ab_mix).empty(); }, 120));
  rig.plant.tds_jump_mv = -800;
  ASSERT_TRUE(rig.run_until([&] { return rig.alarm_raised("sensor_tds"); }, 30)) << alarms(rig);
  EXPECT_NE(rig.raised.back().message.find("jumped"), std::string::npos) << alarms(rig);
}

}  // namespace
}  // namespace hydro::core
