#include <gtest/gtest.h>

#include <cmath>
#include <ostream>

#include "hydro/reservoir/sensors.hpp"

namespace hydro::reservoir {
namespace {

TEST(Sensors, PhProbeFollowsDfrobotFormula) {
  EXPECT_NEAR(ph_probe_mv(7.0, 0.0), 2000.0, 1e-9);  // pH = 3.5 * 2.0 V
  EXPECT_NEAR(ph_probe_mv(7.0, 0.5), 1857.142857, 1e-5);
  EXPECT_DOUBLE_EQ(ph_probe_mv(20.0, 0.0), kVccMv);  // the output saturates at the rail
  for (double ph = 0.5; ph <= 14.0; ph += 0.5) EXPECT_NEAR(ph_from_probe_mv(ph_probe_mv(ph, 0.2), 0.2), ph, 1e-9);
}

struct TdsCase {
  double tds_ppm;
  double temperature_c;
};

void PrintTo(const TdsCase& c, std::ostream* os) { *os << c.tds_ppm << " ppm at " << c.temperature_c << " C"; }

class TdsInverse : public ::testing::TestWithParam<TdsCase> {};

TEST_P(TdsInverse, RoundTripsThroughDfrobotCubic) {
  const auto c = GetParam();
  const double mv = tds_probe_mv(c.tds_ppm, c.temperature_c);
  EXPECT_NEAR(tds_from_probe_mv(mv, c.temperature_c), c.tds_ppm, 1e-6 * std::fmax(1.0, c.tds_ppm));
}

INSTANTIATE_TEST_SUITE_P(Range, TdsInverse,
                         ::testing::Values(TdsCase{1, 25}, TdsCase{110, 25}, TdsCase{800, 25}, TdsCase{1250, 25},
                                           TdsCase{2000, 25}, TdsCase{1000, 15}, TdsCase{1000, 35}));

TEST(Sensors, TdsTemperatureCompensationIsTwoPercentPerDegree) {
  // Warmer water conducts more: the probe voltage for the same TDS scales by
  // 1 + 0.02 (T - 25).
  EXPECT_NEAR(tds_probe_mv(1000.0, 35.0), 1.2 * tds_probe_mv(1000.0, 25.0), 1e-6);
  EXPECT_NEAR(tds_from_probe_mv(1000.0, 25.0), (133.42 - 255.86 + 857.39) * 0.5, 1e-9);
}

TEST(Sensors, SonarEchoIs58MicrosecondsPerCentimetre) {
  const SensorParams p;
  const auto echo = sonar_echo_us(20.0, p);
  ASSERT_TRUE(echo.has_value());
  const double distance_cm = p.sonar_height_cm - 20'000.0 / p.tank_area_cm2;
  EXPECT_NEAR(*echo, distance_cm * 58.0, 1e-9);
  EXPECT_NEAR(volume_for_echo_us(*echo, p), 20.0, 1e-9);
}

TEST(Sensors, SonarHasNoEchoBeyond400Centimetres) {
  SensorParams p;
  p.sonar_height_cm = 450.0;
  EXPECT_FALSE(sonar_echo_us(20.0, p).has_value());  // 450 - 28 cm
  p.sonar_height_cm = 420.0;
  EXPECT_TRUE(sonar_echo_us(20.0, p).has_value());
}

TEST(Sensors, NoiseIsSeededAndHasTheRequestedSigma) {
  Noise a(42);
  Noise b(42);
  double sum = 0.0;
  double sum_sq = 0.0;
  constexpr int n = 20000;
  for (int i = 0; i < n; ++i) {
    const double x = a.gaussian(3.0);
    ASSERT_EQ(x, b.gaussian(3.0));
    sum += x;
    sum_sq += x * x;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.1);
  EXPECT_NEAR(std::sqrt(sum_sq / n), 3.0, 0.1);
  EXPECT_EQ(Noise(1).gaussian(0.0), 0.0);
}

}  // namespace
}  // namespace hydro::reservoir
