// Calibration maths and its safety checks, on the SEN0161 / SEN0244 curves.
#include "hydro/app/calibration.hpp"

#include <gtest/gtest.h>

#include <ostream>
#include "../param_name.hpp"

#include "hydro/core/sensors.hpp"

namespace {

using hydro::app::PendingPoint;

PendingPoint ph_point(double ph, double volts) { return {ph, 0, volts, 25}; }

TEST(Calibration, PhTwoAndThreePointsAreSortedByVolts) {
  // SEN0161: pH = 3.5 V, so pH 7 at 2 V and pH 4 at 1.143 V.
  auto r = hydro::app::solve_ph({ph_point(7, 2.0), ph_point(4, 4.0 / 3.5)}, 3.5);
  ASSERT_TRUE(std::holds_alternative<std::vector<hydro::core::PhCalPoint>>(r));
  auto pts = std::get<std::vector<hydro::core::PhCalPoint>>(r);
  ASSERT_EQ(pts.size(), 2u);
  EXPECT_LT(pts[0].volts, pts[1].volts);
  EXPECT_EQ(pts[0].ph, 4);

  r = hydro::app::solve_ph({ph_point(10, 10 / 3.3), ph_point(4, 4 / 3.6), ph_point(7, 2.0)}, 3.5);
  ASSERT_TRUE(std::holds_alternative<std::vector<hydro::core::PhCalPoint>>(r));
  EXPECT_EQ(std::get<std::vector<hydro::core::PhCalPoint>>(r).size(), 3u);
}

struct BadPh {
  std::vector<PendingPoint> points;
  const char* message_part;
};
// ctest lists a case by this, not as a dump of its bytes.
void PrintTo(const BadPh& c, std::ostream* os) { *os << c.message_part; }

class PhCalibrationErrors : public ::testing::TestWithParam<BadPh> {};
TEST_P(PhCalibrationErrors, AreRefusedWithTheReason) {
  auto r = hydro::app::solve_ph(GetParam().points, 3.5);
  ASSERT_TRUE(std::holds_alternative<std::string>(r));
  EXPECT_NE(std::get<std::string>(r).find(GetParam().message_part), std::string::npos)
      << std::get<std::string>(r);
}
INSTANTIATE_TEST_SUITE_P(
    Table, PhCalibrationErrors,
    ::testing::Values(BadPh{{ph_point(7, 2.0)}, "needs 2 or 3 points, have 1"},
                      BadPh{{ph_point(7, 2), ph_point(4, 1.14), ph_point(10, 2.9), ph_point(9, 2.6)},
                            "needs 2 or 3 points, have 4"},
                      BadPh{{ph_point(7, 2.0), ph_point(4, 2.0)}, "same probe voltage"},
                      // Buffers swapped: the slope has the wrong sign.
                      BadPh{{ph_point(4, 2.0), ph_point(7, 4.0 / 3.5)}, "slope between"},
                      // A dead probe: 3 pH units over 0.3 V is 10 pH/V.
                      BadPh{{ph_point(4, 1.7), ph_point(7, 2.0)}, "70..130 %"}),
    [](const auto& i) { return hydro::test::param_name(i.param.message_part, i.index); });

TEST(Calibration, TdsOnePointSetsK) {
  const double v = 1.0;
  const double at_k1 = hydro::core::tds_ppm_from_volts(v, 25, 1.0);
  auto r = hydro::app::solve_tds_k({{at_k1 * 1.2, 0, v, 25}});
  ASSERT_TRUE(std::holds_alternative<double>(r));
  EXPECT_NEAR(std::get<double>(r), 1.2, 1e-9);

  EXPECT_TRUE(std::holds_alternative<std::string>(hydro::app::solve_tds_k({})));
  EXPECT_TRUE(std::holds_alternative<std::string>(hydro::app::solve_tds_k({{at_k1 * 9, 0, v, 25}})));
  EXPECT_TRUE(std::holds_alternative<std::string>(hydro::app::solve_tds_k({{707, 0, 0.0, 25}})));
}

TEST(Calibration, AddPointReplacesTheSameReference) {
  std::vector<PendingPoint> pending;
  hydro::app::add_point(pending, ph_point(7, 2.0));
  hydro::app::add_point(pending, ph_point(4, 1.1));
  hydro::app::add_point(pending, ph_point(7, 2.05));
  ASSERT_EQ(pending.size(), 2u);
  EXPECT_EQ(pending[0].volts, 2.05);
}

TEST(Calibration, RawWindowSettlesOnlyOnAgreeingValues) {
  hydro::app::RawWindow w;
  for (int v : {500, 501, 502, 500}) w.add(v);
  EXPECT_FALSE(w.settled());  // not enough readings yet
  w.add(503);
  EXPECT_EQ(w.settled(), 501);
  w.add(510);  // moving
  EXPECT_FALSE(w.settled());
  for (int i = 0; i < 5; ++i) w.add(510);
  EXPECT_EQ(w.settled(), 510);
  w.add(std::nullopt);  // probe NA
  EXPECT_FALSE(w.settled());
  EXPECT_FALSE(w.latest());
}

TEST(Calibration, RoundTripsAndOverridesTheConfig) {
  hydro::app::Calibration c;
  c.ph_points = {{1.1, 4}, {2.0, 7}};
  c.ph_saved_ms = 123;
  c.tds_k = 1.3;
  const auto back = hydro::app::calibration_from_json(hydro::app::to_json(c));
  ASSERT_EQ(back.ph_points.size(), 2u);
  EXPECT_EQ(back.ph_points[1].ph, 7);
  EXPECT_EQ(back.tds_k, 1.3);
  EXPECT_FALSE(back.tds_saved_ms);

  hydro::core::SensorsConfig s;
  hydro::app::apply_calibration(s, back);
  EXPECT_EQ(s.ph.points.size(), 2u);
  EXPECT_EQ(s.tds_k, 1.3);
  EXPECT_THROW(hydro::app::calibration_from_json(nlohmann::json::parse(R"({"ph_points":3})")),
               std::runtime_error);
}

// Found by the core_state fuzz target (tests/fuzz): a saved time beyond
// int64 (parsed as a float) was converted with undefined behaviour (UBSan).
TEST(Calibration, SavedTimeMustBeAnInteger) {
  for (const char* text :
       {R"({"ph_points":[],"ph_saved_ms":111714543714543200000,"tds_k":null,"tds_saved_ms":null})",
        R"({"ph_points":[],"ph_saved_ms":null,"tds_k":null,"tds_saved_ms":1.5})"}) {
    SCOPED_TRACE(text);
    try {
      (void)hydro::app::calibration_from_json(nlohmann::json::parse(text));
      FAIL() << "accepted";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("_saved_ms must be an integer"), std::string::npos)
          << e.what();
    }
  }
}

}  // namespace
