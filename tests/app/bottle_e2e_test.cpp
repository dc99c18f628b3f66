// Knowing the bottles end to end (docs/control.md, "Know the bottles"): a
// real hydrod on mega-sim with the real firmware. A stated bottle loses the
// mL of a dose sent over the socket; mega-sim's dry-bottle fault is caught as
// bottle_empty within 2 of the pump's doses, and a refill lifts the lockout.
#include <gtest/gtest.h>

#include <string>
#include <thread>

#include "e2e_rig.hpp"

namespace {

using hydro::apptest::has_alarm;
using hydro::apptest::Rig;
using hydro::apptest::start_sim;
using nlohmann::json;
using namespace std::chrono_literals;

json bottle(hydro::apptest::HydrodProcess& d, json request) {
  request["cmd"] = "bottle";
  return d.request(request);
}

bool locked(const json& status, const char* pump) {
  for (const auto& p : status["locked_out"])
    if (p == pump) return true;
  return false;
}

// Automatic pH Up doses in the history after dose `after_id`.
int ph_up_doses_after(hydro::apptest::HydrodProcess& d, std::int64_t after_id) {
  const auto r = d.request({{"cmd", "history"}, {"kinds", {"doses"}}});
  EXPECT_EQ(r["ok"], true) << r;
  int n = 0;
  for (const auto& dose : r["result"]["doses"])
    if (dose["pump"] == "ph_up" && dose["id"].get<std::int64_t>() > after_id) ++n;
  return n;
}

TEST(BottleEndToEnd, DosesTakeTheirMlAndADryBottleIsCaughtWithinTwoDoses) {
  Rig rig(start_sim({"--ph", "4.5", "--tds-ppm", "1200"}));
  auto& d = rig.start_hydrod();
  json last;
  // hydrod brings the acid start into the band: pH Up's response is learned.
  ASSERT_TRUE(d.wait_for(
      [](const json& s) {
        return s["ph"].is_number() && s["ph"] >= 5.6 && s["ph"] <= 6.4 &&
               s["cycle"]["state"] == "idle";
      },
      100s, &last))
      << last.dump(2);

  auto set = bottle(d, {{"action", "set"}, {"pump", "ph_up"}, {"ml", 500}});
  ASSERT_EQ(set["ok"], true) << set;
  EXPECT_EQ(set["result"]["bottle"]["remaining_ml"], 500.0) << set;
  auto refused = bottle(d, {{"action", "refill"}, {"pump", "ph_down"}});
  EXPECT_EQ(refused["ok"], false) << "no size was stated for pH Down: " << refused;

  const auto dose = d.request({{"cmd", "dose"}, {"pump", "ph_up"}, {"ms", 100}});
  ASSERT_EQ(dose["ok"], true) << dose;
  const double ml = dose["result"]["volume_ml"].get<double>();
  const auto manual_id = dose["result"]["dose_id"].get<std::int64_t>();
  EXPECT_NEAR(d.status()["bottles"]["ph_up"]["remaining_ml"].get<double>(), 500 - ml, 1e-6);
  EXPECT_NEAR(dose["result"]["bottle_remaining_ml"].get<double>(), 500 - ml, 1e-6) << dose;
  const auto events = d.request({{"cmd", "history"}, {"kinds", {"events"}}});
  int bottle_events = 0;
  for (const auto& e : events["result"]["events"])
    if (e["type"] == "bottle" && e["pump"] == "ph_up" && e["action"] == "set") ++bottle_events;
  EXPECT_EQ(bottle_events, 1) << events;

  // The pH Up bottle runs dry; acid from elsewhere (manual pH Down) takes the
  // reservoir below the band, past the reversal margin, so hydrod doses pH Up.
  rig.sim().control({{"cmd", "fault"}, {"bottle", "ph_up"}, {"bottle_state", "empty"}});
  for (int i = 0; i < 8 && rig.sim().state()["ph"].get<double>() > 4.9; ++i) {
    d.request({{"cmd", "dose"}, {"pump", "ph_down"}, {"ms", 1500}});  // busy: tried again
    std::this_thread::sleep_for(4s);
  }
  ASSERT_LE(rig.sim().state()["ph"].get<double>(), 4.9);
  ASSERT_TRUE(
      d.wait_for([](const json& s) { return has_alarm(s, "bottle_empty_ph_up"); }, 100s, &last))
      << last.dump(2);
  EXPECT_TRUE(locked(last, "ph_up")) << last["locked_out"];
  EXPECT_FALSE(has_alarm(last, "no_effect_ph_up")) << "caught before no_effect's 3 doses";
  EXPECT_GE(ph_up_doses_after(d, manual_id), 1);
  EXPECT_LE(ph_up_doses_after(d, manual_id), 2);

  // Refilled: the alarm and the lockout go, the bottle is full again.
  rig.sim().control({{"cmd", "fault"}, {"bottle", "ph_up"}, {"bottle_state", "ok"}});
  auto refill = bottle(d, {{"action", "refill"}, {"pump", "ph_up"}});
  ASSERT_EQ(refill["ok"], true) << refill;
  const auto after = d.status();
  EXPECT_FALSE(has_alarm(after, "bottle_empty_ph_up")) << after["alarms"];
  EXPECT_FALSE(locked(after, "ph_up"));
  EXPECT_EQ(after["bottles"]["ph_up"]["remaining_ml"], 500.0);
  rig.stop_hydrod();
}

}  // namespace
