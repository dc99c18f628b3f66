#include "hydro/core/sensors.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace hydro::core {
namespace {

TEST(Conversion, AdcToVolts) {
  struct Case { int adc; double vref, volts; };
  for (const auto& c : {Case{0, 5.0, 0.0}, Case{512, 5.0, 2.5}, Case{1023, 5.0, 4.9951171875},
                        Case{256, 3.3, 0.825}})
    EXPECT_DOUBLE_EQ(adc_to_volts(c.adc, c.vref), c.volts) << c.adc;
}

TEST(Conversion, PhDefaultAndCalibrated) {
  const PhConversion def;  // SEN0161: 3.5 * V + 0
  PhConversion shifted;
  shifted.offset_ph = -0.12;
  PhConversion two;
  two.points = {{1.50, 4.0}, {2.00, 7.0}};  // 6 pH/V through (1.5, 4)
  PhConversion three;
  three.points = {{1.50, 4.0}, {2.00, 7.0}, {2.60, 10.0}};  // acid 6 pH/V, alkaline 5 pH/V
  struct Case { const PhConversion* conv; double volts, ph; };
  const Case cases[] = {
      {&def, 0.0, 0.0},      {&def, 2.0, 7.0},       {&def, 1.2857142857, 4.5},
      {&shifted, 2.0, 6.88}, {&two, 1.5, 4.0},       {&two, 2.0, 7.0},
      {&two, 1.75, 5.5},     {&two, 2.5, 10.0},      {&three, 1.75, 5.5},
      {&three, 2.0, 7.0},    {&three, 2.3, 8.5},     {&three, 2.6, 10.0},
      {&three, 1.0, 1.0},    {&three, 2.8, 11.0},
  };
  for (const auto& c : cases)
    EXPECT_NEAR(ph_from_volts(*c.conv, c.volts), c.ph, 1e-9) << c.volts;
}

TEST(Conversion, TdsFollowsDfrobotSen0244) {
  // Expected values computed by hand from DFRobot's sample sketch
  // (GravityTDS): compV = V / (1 + 0.02 (T - 25));
  // tds = (133.42 compV^3 - 255.86 compV^2 + 857.39 compV) * 0.5 * K.
  struct Case { double volts, temp_c, k, ppm; };
  const Case cases[] = {
      {0.0, 25, 1.0, 0.0},
      {1.0, 25, 1.0, 367.475},        // (133.42 - 255.86 + 857.39) / 2
      {0.5, 25, 1.0, 190.70375},
      {2.0, 25, 1.0, 879.35},         // (1067.36 - 1023.44 + 1714.78) / 2
      {2.3, 25, 1.0, 1120.90937},     // the sensor's 2.3 V full-scale output
      {1.0, 25, 1.2, 440.97},
      {1.1, 30, 1.0, 367.475},        // 1.1 V at 30 °C compensates to 1.0 V
      {0.9, 20, 1.0, 367.475},        // 0.9 V at 20 °C compensates to 1.0 V
  };
  for (const auto& c : cases)
    EXPECT_NEAR(tds_ppm_from_volts(c.volts, c.temp_c, c.k), c.ppm, 0.01) << c.volts << " V";
}

TEST(Conversion, Temperature) {
  struct Case { TemperatureSensor s; double volts, c; };
  for (const auto& c : {Case{TemperatureSensor::lm35, 0.25, 25.0}, Case{TemperatureSensor::lm35, 0.0, 0.0},
                        Case{TemperatureSensor::tmp36, 0.75, 25.0}, Case{TemperatureSensor::tmp36, 0.5, 0.0}})
    EXPECT_NEAR(temperature_c_from_volts(c.s, c.volts), c.c, 1e-9);
}

TEST(Conversion, SonarDistance) {
  EXPECT_DOUBLE_EQ(distance_cm_from_echo(580, SoundSpeed::fixed, 58.0, 25), 10.0);
  EXPECT_DOUBLE_EQ(distance_cm_from_echo(1160, SoundSpeed::fixed, 58.0, 0), 20.0);
  // 20 °C: c = 343.42 m/s -> 1000 us round trip = 17.171 cm
  EXPECT_NEAR(distance_cm_from_echo(1000, SoundSpeed::temperature, 58.0, 20), 17.171, 1e-3);
  EXPECT_NEAR(distance_cm_from_echo(1000, SoundSpeed::temperature, 58.0, 0), 16.565, 1e-3);
}

TEST(Conversion, VolumeGeometry) {
  Reservoir rect;
  rect.shape = ReservoirShape::rectangular;  // 40 x 30 cm
  rect.sensor_height_cm = 30;
  Reservoir cyl;
  cyl.shape = ReservoirShape::cylindrical;
  cyl.diameter_cm = 20;
  cyl.sensor_height_cm = 50;
  Reservoir table;
  table.shape = ReservoirShape::table;
  table.table = {{5, 25}, {10, 20}, {30, 0}};
  struct Case { const Reservoir* r; double distance_cm, litres; };
  const Case cases[] = {
      {&rect, 30, 0.0},   {&rect, 40, 0.0},  // below the bottom: empty, never negative
      {&rect, 10, 24.0},  {&rect, 13.333333333333334, 20.0},
      {&cyl, 50, 0.0},    {&cyl, 0, 15.707963267948966},  // pi * 10^2 * 50 / 1000
      {&table, 2, 25.0},  {&table, 5, 25.0}, {&table, 7.5, 22.5},
      {&table, 20, 10.0}, {&table, 31, 0.0},
  };
  for (const auto& c : cases)
    EXPECT_NEAR(volume_l_from_distance(*c.r, c.distance_cm), c.litres, 1e-9) << c.distance_cm;
}

// ---- plausibility ----

class Channel : public ::testing::Test {
 protected:
  Plausibility limits{0.0, 14.0, 1.0, 0.001, 600};
  FilterConfig filter{5, 3, 5};
  SensorChannel ch{limits, filter, "pH"};
  MonoMs t = 0;
  void feed(std::optional<double> v, int times = 1) {
    for (int i = 0; i < times; ++i) ch.add(t += 1000, v);
  }
};

TEST_F(Channel, MedianIgnoresSingleGlitch) {
  for (double v : {6.0, 6.1, 5.9, 6.0, 6.05}) feed(v);
  EXPECT_NEAR(*ch.value(), 6.0, 1e-9);
  feed(9.5);  // a spike: rejected, median unchanged, no fault yet
  EXPECT_TRUE(ch.healthy());
  EXPECT_NEAR(*ch.value(), 6.0, 1e-9);
}

TEST_F(Channel, FaultsAfterConsecutiveBadSamplesAndClears) {
  struct Case { std::optional<double> bad; SensorFault fault; };
  for (const auto& c : {Case{std::nullopt, SensorFault::na}, Case{15.0, SensorFault::range},
                        Case{-1.0, SensorFault::range}, Case{9.0, SensorFault::spike}}) {
    ch.reset();
    feed(6.0, 5);
    feed(c.bad, 2);
    EXPECT_TRUE(ch.healthy());
    feed(c.bad);
    EXPECT_EQ(ch.fault(), c.fault);
    EXPECT_FALSE(ch.value());
    EXPECT_FALSE(ch.fault_detail().empty());
    feed(6.0, 4);
    EXPECT_FALSE(ch.healthy()) << "needs clear_after good samples";
    feed(6.0);
    EXPECT_TRUE(ch.healthy());
    EXPECT_NEAR(*ch.value(), 6.0, 1e-9);
  }
}

TEST_F(Channel, SpikeFaultRelearnsTheNewLevel) {
  feed(6.0, 5);
  feed(8.0, 3);  // a genuine jump looks like spikes first
  EXPECT_EQ(ch.fault(), SensorFault::spike);
  feed(8.0, 5);
  EXPECT_TRUE(ch.healthy());
  EXPECT_NEAR(*ch.value(), 8.0, 1e-9);
}

// A dose the controller started: the step it makes is expected, in its
// direction and up to its reach; everything else is judged as ever.
TEST_F(Channel, ExpectedStepAcceptsTheDoseAndStillFaultsOnTheRest) {
  struct Case {
    const char* what;
    StepDirection direction;
    std::optional<double> sample;  // fed fault_after times, 1 s apart, from a median of 6.0
    SensorFault fault;             // after them
  };
  // Up by at most 2.0 (so up to 6 + 2 + the spike limit 1.0 = 9.0); down by at most 2.0.
  const Case cases[] = {
      {"the dosed step", StepDirection::up, 8.5, SensorFault::none},
      {"the dosed step at the reach plus the spike limit", StepDirection::up, 9.0,
       SensorFault::none},
      {"beyond what the dose can do", StepDirection::up, 9.5, SensorFault::spike},
      {"a jump against the dose", StepDirection::up, 4.5, SensorFault::spike},
      {"a dose down", StepDirection::down, 3.5, SensorFault::none},
      {"a jump up against a dose down", StepDirection::down, 7.5, SensorFault::spike},
      {"NA while the dose mixes", StepDirection::up, std::nullopt, SensorFault::na},
      {"out of range while the dose mixes", StepDirection::up, 14.5, SensorFault::range},
  };
  for (const auto& c : cases) {
    ch.reset();
    feed(6.0, 5);
    ch.expect_step(t, {c.direction, 2.0, t + 60'000});
    feed(c.sample, filter.fault_after);
    EXPECT_EQ(ch.fault(), c.fault) << c.what;
    if (c.fault == SensorFault::none) {
      EXPECT_NEAR(*ch.value(), *c.sample, 1e-9) << c.what;
    }
  }
}

TEST_F(Channel, ExpectedStepEndsAndTheNormalRuleAppliesAgainstTheNewMedian) {
  feed(6.0, 5);
  ch.expect_step(t, {StepDirection::up, 2.0, t + 10'000});
  feed(7.5, 5);  // the dose arrives within the window
  EXPECT_TRUE(ch.healthy());
  EXPECT_NEAR(*ch.value(), 7.5, 1e-9);
  feed(7.5, 10);  // the window is over
  feed(9.0, filter.fault_after);  // a further jump is a spike again
  EXPECT_EQ(ch.fault(), SensorFault::spike);
}

TEST_F(Channel, ExpectedStepsAddUpFromTheFirstMedian) {
  feed(6.0, 5);
  ch.expect_step(t, {StepDirection::up, 1.0, t + 60'000});
  ch.expect_step(t, {StepDirection::up, 1.5, t + 60'000});
  feed(9.4, filter.fault_after);  // 6 + 1 + 1.5 + the spike limit 1.0 = 9.5
  EXPECT_TRUE(ch.healthy());
}

TEST_F(Channel, NoStepExpectedWithoutADose) {
  feed(6.0, 5);
  ch.expect_step(t, {StepDirection::up, 0.0, t + 60'000});   // a dose that cannot move it
  ch.expect_step(t, {StepDirection::up, 2.0, t});            // a window already over
  feed(8.0, filter.fault_after);
  EXPECT_EQ(ch.fault(), SensorFault::spike);
}

TEST_F(Channel, StuckValue) {
  feed(6.0, 599);
  EXPECT_TRUE(ch.healthy());
  feed(6.0005, 2);  // inside the noise band: still "no change"
  EXPECT_EQ(ch.fault(), SensorFault::stuck);
  feed(6.02);  // moved: the stuck timer restarts
  feed(6.02, 4);
  EXPECT_TRUE(ch.healthy());
}

TEST_F(Channel, StaleWhenNoSamples) {
  feed(6.0, 5);
  ch.check_stale(t + 9000, 0, 10000);
  EXPECT_TRUE(ch.healthy());
  ch.check_stale(t + 10000, 0, 10000);
  EXPECT_EQ(ch.fault(), SensorFault::stale);
  t += 10000;
  feed(6.0, 5);
  EXPECT_TRUE(ch.healthy());
}

TEST_F(Channel, StaleCountsFromWhenSamplesWereExpected) {
  ch.check_stale(50000, 45000, 10000);  // link came back 5 s ago: not stale yet
  EXPECT_TRUE(ch.healthy());
  ch.check_stale(55000, 45000, 10000);
  EXPECT_EQ(ch.fault(), SensorFault::stale);
}

TEST_F(Channel, SettledNeedsFreshAgreeingSamples) {
  feed(6.0, 3);
  const MonoMs since = t + 1;
  EXPECT_FALSE(ch.settled(since, 3, 0.1));
  feed(6.0);
  feed(6.3);
  feed(6.05);
  EXPECT_FALSE(ch.settled(since, 3, 0.1)) << "spread 0.3 > 0.1";
  feed(6.05, 3);
  EXPECT_NEAR(*ch.settled(since, 3, 0.1), 6.05, 1e-9);
}

}  // namespace
}  // namespace hydro::core
