// Manual water on the calibrated reservoir model (issue 20, item 4): the
// model's bucket spills what goes past its 25 L, so overflow is measured,
// not inferred from the sonar.
#include <gtest/gtest.h>

#include <string>

#include "reservoir_plant.hpp"

namespace hydro::core::testing {
namespace {

// The run: 4 x `dose water 30000ms` into 20 L of the 25 L bucket
// spilled 7 L. Each is asked as soon as the last one's relay is off.
TEST(ManualWater, FourBigDosesNeverPassTheHighMarkOnTheReservoirModel) {
  BasicRig<ReservoirPlant> r(test_config());
  r.start();
  r.run_s(30);
  double highest_l = 0;
  int accepted = 0;
  for (int i = 0; i < 4; ++i) {
    for (int s = 0; s < 600 && r.c.status(r.now).pumps[index(Pump::water)].on; ++s) {
      r.step();
      highest_l = std::max(highest_l, r.plant.r.volume_l());
    }
    // Until the level settles the dose is refused as "not settled": ask again.
    for (int tries = 0; tries < 60; ++tries) {
      auto res = r.c.manual_dose(r.now, Pump::water, 30000);
      if (res.ok) {
        ++accepted;
        r.handle(res.actions);
        break;
      }
      EXPECT_TRUE(res.error.find("has not settled") != std::string::npos ||
                  res.error.find("past level.high_l") != std::string::npos)
          << res.error;
      r.run_s(1);
      highest_l = std::max(highest_l, r.plant.r.volume_l());
    }
  }
  for (int s = 0; s < 1200; ++s) {
    r.step();
    highest_l = std::max(highest_l, r.plant.r.volume_l());
  }
  EXPECT_GE(accepted, 1);
  EXPECT_LE(highest_l, r.cfg_.level.high_l);
  EXPECT_EQ(r.plant.r.overflow_l(), 0.0);
}

}  // namespace
}  // namespace hydro::core::testing
