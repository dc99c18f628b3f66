// The controller with the real FIS (hydro::fis, config/paper.json's: the
// paper's rule base) on the paper's experiments (Table II): every start reaches the
// band in a few steps, never doses pH Up and pH Down in one cycle, and the
// first doses match the paper's simulated active times.
#include "real_fis.hpp"
#include "rig.hpp"

namespace hydro::core {
namespace {

using namespace hydro::core::testing;


// Pump effects fitted to Table II: pH Down 1786 ms moved 10.55 -> 8.67, pH Up
// 663 ms moved 4.02 -> 4.96 against 4310 ms of AB mix, AB 4274 ms gave +1014 ppm.
Plant paper_plant(double ph, double tds) {
  Plant p;
  p.ph = ph;
  p.tds_ppm = tds;
  p.ph_per_up_ms = 0.0016;
  p.ph_per_down_ms = 0.00105;
  p.ppm_per_ab_ms = 0.237;
  p.ph_per_ab_ms = 0.00004;
  return p;
}

TEST(PaperFis, ExperimentsReachTheBand) {
  struct Case { double ph, tds; };
  const Case cases[] = {{6.35, 110}, {6.09, 946}, {4.02, 272}, {4.54, 117}, {10.55, 324}, {9.46, 531}};
  for (const auto& c : cases) {
    Rig r(test_config(), {}, paper_fis());
    r.plant = paper_plant(c.ph, c.tds);
    r.start();
    EXPECT_TRUE(r.run_until([&] { return in_band(r.plant) && r.c.state() == CycleState::idle; }, 1800))
        << "start pH " << c.ph << " TDS " << c.tds << ": now pH " << r.plant.ph << " TDS "
        << r.plant.tds_ppm;
    EXPECT_LE(r.cycles().size(), 4u) << "start pH " << c.ph;
    expect_no_up_and_down_in_one_cycle(r);
    EXPECT_TRUE(r.raised.empty()) << r.raised.front().code << ": " << r.raised.front().message;
  }
}

TEST(PaperFis, FirstDosesAreTheFisAnswerForTheTrueReading) {
  // The paper's simulation (Figs. 14-15): pH 4.54 / 272 ppm -> pH Up 689.09 ms;
  // pH 10.55 / 324 ppm -> pH Down 1800.89 ms. The probe reads through a 10-bit
  // ADC (0.017 pH, ~1.6 ppm per count), so the controller's input differs slightly.
  const auto fis = paper_fis();
  struct Case { double ph, tds; Pump pump; double paper_ms; };
  const Case cases[] = {
      {4.54, 272, Pump::ph_up, 689.09},
      {4.54, 272, Pump::ab_mix, 0},
      {10.55, 324, Pump::ph_down, 1800.89},
  };
  for (const auto& c : cases) {
    Rig r(test_config(), {}, fis);
    r.plant = paper_plant(c.ph, c.tds);
    r.start();
    ASSERT_TRUE(r.run_until([&] { return !r.pulses_of(c.pump).empty(); }, 60));
    const auto want = fis(c.ph, c.tds);
    const double ms = c.pump == Pump::ph_up     ? want.ph_up_ms
                      : c.pump == Pump::ph_down ? want.ph_down_ms
                                                : want.ab_mix_ms;
    const int sent = r.pulses_of(c.pump).front().pulse_ms;
    EXPECT_NEAR(sent, std::min(ms, 1.0 * r.cfg_.dosing.pumps[index(c.pump)].max_dose_ms), 40)
        << to_string(c.pump);
    if (c.paper_ms > 0) {
      EXPECT_NEAR(ms, c.paper_ms, 5) << to_string(c.pump);
    }
  }
}

}  // namespace
}  // namespace hydro::core
