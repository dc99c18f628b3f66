// A crop on the real firmware (issue 21, docs/control.md "Drift"): mega-sim
// grows an ammonium-fed crop whose acid flux needs a pH Up dose every few
// minutes, tops the tank up with hard water, and gives pH Up a small bottle.
// A real hydrod at the test timing keeps pH in band with no reversal,
// corrects what it learns for the drift during each mixing wait, and raises
// bottle_empty_ph_up once the stated bottle is used up.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <string>
#include <thread>

#include "e2e_rig.hpp"

namespace {

using hydro::apptest::has_alarm;
using hydro::apptest::Rig;
using hydro::apptest::start_sim;
using nlohmann::json;
using namespace std::chrono_literals;

TEST(GrowEndToEnd, AnAcidCropIsHeldInBandWithoutAReversalAndTheDryBottleIsCaught) {
  // -12 mol/day of acid from the crop: about 0.12 pH a minute, a dose every
  // three minutes or so once the response is learned. The grower states the
  // bottle, a small one: it is used up by the second dose.
  Rig rig(start_sim({"--ph", "5.62", "--tds-ppm", "1200", "--crop-base-mmol-per-day", "-12000",
                     "--supply-alkalinity-meq-l", "4", "--bottle-ml", "ph_up=15"}));
  auto& d = rig.start_hydrod();
  const auto set = d.request({{"cmd", "bottle"}, {"action", "set"}, {"pump", "ph_up"}, {"ml", 15}});
  ASSERT_EQ(set["ok"], true) << set;
  double lo = 14, hi = 0;
  bool dry_seen = false;
  json last;
  const auto deadline = std::chrono::steady_clock::now() + 120s;
  while (std::chrono::steady_clock::now() < deadline) {
    const json sim = rig.sim().state();
    const double ph = sim["ph"].get<double>();
    const bool dry = sim["faults"]["bottles"].value("ph_up", "") == "empty";
    // Judged while the bottle can still hold the band.
    if (!dry) lo = std::min(lo, ph), hi = std::max(hi, ph);
    dry_seen = dry_seen || dry;
    last = d.status();
    if (dry_seen && has_alarm(last, "bottle_empty_ph_up")) break;
    std::this_thread::sleep_for(500ms);
  }
  ASSERT_TRUE(dry_seen) << "the 15 mL bottle never ran dry: " << rig.sim().state().dump();
  EXPECT_TRUE(has_alarm(last, "bottle_empty_ph_up")) << last["alarms"].dump(2);
  EXPECT_GE(lo, 5.5) << "pH fell out of the band before the bottle ran dry";
  EXPECT_LE(hi, 6.5);
  // Every automatic pH dose was pH Up: no reversal.
  const auto h = d.request({{"cmd", "history"}, {"kinds", {"doses"}}});
  ASSERT_EQ(h["ok"], true) << h;
  int up = 0, down = 0;
  for (const auto& dose : h["result"]["doses"]) {
    if (dose["pump"] == "ph_up") ++up;
    if (dose["pump"] == "ph_down") ++down;
  }
  EXPECT_GE(up, 2) << "the drift needs a dose every few minutes";
  EXPECT_EQ(down, 0) << h["result"]["doses"].dump(2);
  // No alarm but the dry bottle's (and the no_effect that may share its spell).
  for (const auto& a : last["alarms"]) {
    const std::string code = a["code"];
    EXPECT_TRUE(code == "bottle_empty_ph_up" || code == "no_effect_ph_up") << a.dump();
  }
}

}  // namespace
