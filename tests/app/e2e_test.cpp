// End to end: a real hydrod against mega-sim running the real firmware over a
// pty, with a real SQLite history. mega-sim runs at --speed 1 with a short
// mixing lag; hydrod mixes 8 s. Each test stays well under two minutes.
#include <signal.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "e2e_rig.hpp"

namespace {

using hydro::apptest::HydrodProcess;
using hydro::apptest::Rig;
using hydro::apptest::has_alarm;
using hydro::apptest::on_time_ms;
using hydro::apptest::start_sim;
using hydro::simtest::MegaSim;
using nlohmann::json;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

json history(HydrodProcess& d, const json& kinds) {
  auto r = d.request({{"cmd", "history"}, {"kinds", kinds}});
  EXPECT_EQ(r["ok"], true) << r;
  return r["result"];
}

TEST(EndToEnd, AcidLowTdsReservoirReachesTheBand) {
  Rig rig(start_sim({"--ph", "4.5", "--tds-ppm", "300"}));
  auto& d = rig.start_hydrod();
  json last;
  const bool in_band = d.wait_for(
      [](const json& s) {
        return s["ph"].is_number() && s["tds_ppm"].is_number() && s["ph"] >= 5.5 &&
               s["ph"] <= 6.5 && s["tds_ppm"] >= 1050 && s["tds_ppm"] <= 1400;
      },
      110s, &last);
  EXPECT_TRUE(in_band) << last.dump(2);
  const auto plant = rig.sim().state();
  EXPECT_GE(plant["ph"].get<double>(), 5.5) << plant;
  EXPECT_GE(plant["tds_ppm"].get<double>(), 1050) << plant;
  EXPECT_GT(plant["on_time_ms"]["ph_up"].get<double>(), 0);
  EXPECT_GT(plant["on_time_ms"]["ab_mix"].get<double>(), 0);
  EXPECT_EQ(plant["on_time_ms"]["ph_down"].get<double>(), 0);

  // Every dose is in the database, finished, with the FIS's reason.
  const auto h = history(d, {"doses", "readings", "cycles"});
  ASSERT_FALSE(h["doses"].empty());
  double ph_up_ms = 0;
  // No pH Up/Down oscillation on the way (issue 8): count direction changes.
  int reversals = 0;
  std::string last_ph_pump;
  for (const auto& dose : h["doses"]) {
    EXPECT_EQ(dose["state"], "done") << dose;
    if (dose["pump"] == "ph_up") ph_up_ms += dose["pulse_ms"].get<double>();
    if (dose["pump"] != "ph_up" && dose["pump"] != "ph_down") continue;
    if (!last_ph_pump.empty() && dose["pump"] != last_ph_pump) ++reversals;
    last_ph_pump = dose["pump"].get<std::string>();
  }
  EXPECT_EQ(reversals, 0) << h["doses"].dump(2);
  // The firmware's own timing of the relay matches what the daemon recorded.
  EXPECT_NEAR(plant["on_time_ms"]["ph_up"].get<double>(), ph_up_ms, 5.0 * static_cast<double>(h["doses"].size()));
  EXPECT_FALSE(h["readings"].empty());
  EXPECT_TRUE(last["link"]["last_reading_to_pulse_ms"].is_number()) << last["link"];
  rig.stop_hydrod();
}

TEST(EndToEnd, DisconnectedPhProbeStopsPhDosingAndRaisesAnAlarm) {
  Rig rig(start_sim({"--ph", "4.5", "--tds-ppm", "1200"}));
  rig.sim().control({{"cmd", "fault"}, {"ph_probe", "disconnected"}});
  auto& d = rig.start_hydrod();
  json last;
  EXPECT_TRUE(d.wait_for([](const json& s) { return has_alarm(s, "sensor_ph"); }, 60s, &last))
      << last.dump(2);
  EXPECT_TRUE(last["ph"].is_null());
  EXPECT_EQ(last["alarm_active"], true);
  // Long enough for several cycles: an acid reservoir, and still no pH dose.
  std::this_thread::sleep_for(20s);
  EXPECT_EQ(on_time_ms(rig.sim(), "ph_up"), 0);
  EXPECT_EQ(on_time_ms(rig.sim(), "ph_down"), 0);
  // The alarm is in the history too.
  const auto h = history(d, {"alarms"});
  ASSERT_FALSE(h["alarms"].empty());
  EXPECT_EQ(h["alarms"][0]["code"].get<std::string>().rfind("sensor_ph", 0), 0u) << h;
  rig.stop_hydrod();
}

TEST(EndToEnd, DailyCapHoldsAcrossARestart) {
  // An empty pH Up bottle keeps the reservoir acid, so the daemon keeps
  // wanting pH Up until the daily cap stops it.
  Rig rig(start_sim({"--ph", "4.5", "--tds-ppm", "1200"}));
  rig.sim().control({{"cmd", "fault"}, {"bottle", "ph_up"}, {"bottle_state", "empty"}});
  // The paper's doses (the FIS's ~680 ms, clamped to 400) fill the day to
  // exactly 1000 ms; adaptive ones would be shaped smaller and stop within a
  // minimum pulse of it.
  const json caps = {
      {"control", {{"adaptive", false}}},
      {"dosing",
       {{"no_effect_doses", 100},
        {"pumps", {{"ph_up", {{"max_dose_ms", 400}, {"max_day_ms", 1000}, {"min_pulse_ms", 50}}}}}}}};
  auto& d = rig.start_hydrod(caps);
  json last;
  ASSERT_TRUE(d.wait_for([](const json& s) { return s["today"]["ph_up"]["ms"] >= 1000; }, 100s, &last))
      << last.dump(2);
  // Let the last pulse finish, then restart the daemon on the same state.
  std::this_thread::sleep_for(2s);
  rig.stop_hydrod();
  const double before = on_time_ms(rig.sim(), "ph_up");
  EXPECT_NEAR(before, 1000, 10);
  auto& again = rig.start_hydrod(caps);
  EXPECT_EQ(again.status()["today"]["ph_up"]["ms"], 1000);
  auto manual = again.request({{"cmd", "dose"}, {"pump", "ph_up"}, {"ms", 100}});
  EXPECT_EQ(manual["ok"], false) << manual;
  EXPECT_EQ(manual["error"]["code"], "refused");
  // Several cycles of an acid reservoir: not one more millisecond of pH Up.
  std::this_thread::sleep_for(25s);
  EXPECT_EQ(on_time_ms(rig.sim(), "ph_up"), before);
  rig.stop_hydrod();
}

TEST(EndToEnd, EmptyBottleLocksThePumpOut) {
  Rig rig(start_sim({"--ph", "4.5", "--tds-ppm", "1200"}));
  rig.sim().control({{"cmd", "fault"}, {"bottle", "ph_up"}, {"bottle_state", "empty"}});
  auto& d = rig.start_hydrod({{"dosing", {{"no_effect_doses", 2}}}});
  json last;
  EXPECT_TRUE(d.wait_for([](const json& s) { return has_alarm(s, "no_effect_ph_up"); }, 100s, &last))
      << last.dump(2);
  EXPECT_NE(std::find(last["locked_out"].begin(), last["locked_out"].end(), "ph_up"),
            last["locked_out"].end())
      << last["locked_out"];
  std::this_thread::sleep_for(2s);
  const double locked_at = on_time_ms(rig.sim(), "ph_up");
  EXPECT_GT(locked_at, 0);
  std::this_thread::sleep_for(20s);
  EXPECT_EQ(on_time_ms(rig.sim(), "ph_up"), locked_at);
  rig.stop_hydrod();
}

TEST(EndToEnd, EmptySupplyTimesTheFillOut) {
  Rig rig(start_sim({"--ph", "6.0", "--tds-ppm", "1200", "--volume-l", "17"}));
  rig.sim().control({{"cmd", "fault"}, {"supply", "empty"}});
  auto& d = rig.start_hydrod({{"level", {{"max_fill_s", 15}, {"no_rise_s", 10}}}});
  json last;
  EXPECT_TRUE(d.wait_for([](const json& s) { return has_alarm(s, "fill_"); }, 90s, &last))
      << last.dump(2);
  // The lockout may come while the last chunk still runs: on a loaded
  // machine the simulated Mega falls behind the wall clock, and hydrod
  // stops waiting for its DONE after the grace. Measure once it is off.
  for (int i = 0; i < 100 && rig.sim().state()["relays"]["water"].get<bool>(); ++i)
    std::this_thread::sleep_for(200ms);
  std::this_thread::sleep_for(2s);
  const double pumped = on_time_ms(rig.sim(), "water");
  EXPECT_GT(pumped, 0);
  EXPECT_LE(pumped, 15000 + 100);
  std::this_thread::sleep_for(15s);
  EXPECT_EQ(on_time_ms(rig.sim(), "water"), pumped);
  // Under load a missed DONE can let no_rise_s pass first: either lockout
  // is right, and the fill record names the one that was raised.
  std::string alarm;
  for (const auto& a : last["alarms"])
    if (a["code"].get<std::string>().rfind("fill_", 0) == 0) alarm = a["code"];
  EXPECT_TRUE(alarm == "fill_timeout" || alarm == "fill_no_rise") << last.dump(2);
  const auto h = history(d, {"fills"});
  ASSERT_FALSE(h["fills"].empty()) << h;
  EXPECT_EQ("fill_" + h["fills"][0]["outcome"].get<std::string>(), alarm) << h;
  rig.stop_hydrod();
}

TEST(EndToEnd, PulledLinkNeitherCrashesNorDosesAndReconnects) {
  Rig rig(start_sim({"--ph", "4.5", "--tds-ppm", "300"}));
  auto& d = rig.start_hydrod();
  json last;
  // Mid-cycle: the first dose has started.
  ASSERT_TRUE(d.wait_for([](const json& s) { return s["cycle"]["state"] == "dosing"; }, 60s, &last))
      << last.dump(2);
  rig.plug(nullptr);  // mega-sim quits: the pty vanishes under the daemon
  EXPECT_TRUE(d.wait_for([](const json& s) { return s["link"]["up"] == false; }, 20s, &last))
      << last.dump(2);
  std::this_thread::sleep_for(5s);
  ASSERT_TRUE(d.running()) << d.log();
  EXPECT_EQ(d.status()["cycle"]["state"], "link_down");
  auto manual = d.request({{"cmd", "dose"}, {"pump", "ph_up"}, {"ms", 100}});
  EXPECT_EQ(manual["ok"], false) << manual;

  // A Mega in band is plugged in at the same path: the link comes back, and
  // nothing from before the outage is replayed on it.
  rig.plug(start_sim({"--ph", "6.0", "--tds-ppm", "1200"}));
  EXPECT_TRUE(d.wait_for([](const json& s) { return s["link"]["up"] == true; }, 30s, &last))
      << last.dump(2);
  EXPECT_GE(last["link"]["reconnects"].get<int>(), 1);
  std::this_thread::sleep_for(15s);
  for (const char* pump : {"ph_up", "ph_down", "ab_mix", "water"})
    EXPECT_EQ(on_time_ms(rig.sim(), pump), 0) << pump;
  // The dose cut by the outage is on record as interrupted or done, never lost.
  const auto h = history(d, {"doses"});
  ASSERT_FALSE(h["doses"].empty());
  for (const auto& dose : h["doses"]) EXPECT_NE(dose["state"], "pending") << dose;
  rig.stop_hydrod();
}

// Issue 20: a stall past the firmware's 5 s host timeout (SIGSTOP here; a
// blocked disk or a flood of commands alike) latches FAILSAFE while the link
// stays up. hydrod must clear it and dose again; before, every later PULSE
// got "ERR PULSE failsafe" while `dose` answered ok.
TEST(EndToEnd, AStallPastTheHostTimeoutIsRecoveredAndTheNextDosePumps) {
  Rig rig(start_sim({"--ph", "6.0", "--tds-ppm", "1200"}));
  auto& d = rig.start_hydrod();
  json last;
  ASSERT_TRUE(d.wait_for([](const json& s) { return s["link"]["up"] == true; }, 30s, &last))
      << last.dump(2);
  ASSERT_EQ(::kill(d.pid(), SIGSTOP), 0);
  std::this_thread::sleep_for(6500ms);
  ASSERT_EQ(::kill(d.pid(), SIGCONT), 0);
  // The firmware latched (its log says so), and hydrod cleared it.
  for (int i = 0; i < 100 && d.log().find("FAILSAFE cleared") == std::string::npos; ++i)
    std::this_thread::sleep_for(100ms);
  ASSERT_NE(d.log().find("FAILSAFE cleared"), std::string::npos) << d.log();
  const double before = on_time_ms(rig.sim(), "ph_up");
  json dose;
  // The cycle measures afresh first: until then a dose is refused, by name.
  for (int i = 0; i < 60; ++i) {
    dose = d.request({{"cmd", "dose"}, {"pump", "ph_up"}, {"ms", 200}});
    if (dose["ok"] == true) break;
    EXPECT_FALSE(dose["error"]["message"].get<std::string>().empty()) << dose;
    std::this_thread::sleep_for(500ms);
  }
  ASSERT_EQ(dose["ok"], true) << dose << d.log();
  // ok means the firmware took the PULSE: the relay runs.
  for (int i = 0; i < 50 && on_time_ms(rig.sim(), "ph_up") < before + 150; ++i)
    std::this_thread::sleep_for(100ms);
  EXPECT_GE(on_time_ms(rig.sim(), "ph_up"), before + 150) << d.log();
  EXPECT_FALSE(has_alarm(d.status(), "firmware_failsafe")) << d.status().dump(2);
  EXPECT_FALSE(has_alarm(d.status(), "pulse_rejected")) << d.status().dump(2);
  rig.stop_hydrod();
}

TEST(EndToEnd, SighupWithABrokenConfigKeepsTheOldOne) {
  Rig rig(start_sim({"--ph", "6.0", "--tds-ppm", "1200"}));
  auto& d = rig.start_hydrod();
  const auto good = d.config();
  EXPECT_EQ(d.status()["band"]["ph_min"], 5.5);

  d.write_config("{ \"control\": { \"mix_s\": 8, oops } }");
  d.signal(SIGHUP);
  std::this_thread::sleep_for(1s);
  auto bad_values = good;
  bad_values["control"]["ph_min"] = 7.0;  // above ph_max
  bad_values["socket"]["mode"] = "0666";
  d.write_config(bad_values.dump());
  d.signal(SIGHUP);
  auto reply = d.request({{"cmd", "reload"}});
  EXPECT_EQ(reply["ok"], false);
  EXPECT_EQ(reply["error"]["code"], "refused");
  ASSERT_TRUE(reply["error"]["details"].is_array()) << reply;
  EXPECT_GE(reply["error"]["details"].size(), 2u) << reply;
  ASSERT_TRUE(d.running());
  EXPECT_EQ(d.status()["band"]["ph_min"], 5.5);
  const auto log = d.log();
  EXPECT_NE(log.find("invalid JSON"), std::string::npos) << log;
  EXPECT_NE(log.find("control.ph_min"), std::string::npos) << log;
  EXPECT_NE(log.find("socket.mode"), std::string::npos) << log;

  auto changed = good;
  changed["control"]["ph_min"] = 5.8;
  d.write_config(changed.dump());
  d.signal(SIGHUP);
  json last;
  EXPECT_TRUE(d.wait_for([](const json& s) { return s["band"]["ph_min"] == 5.8; }, 10s, &last))
      << last["band"];
  rig.stop_hydrod();
}

TEST(EndToEnd, SocketRejectsMalformedRequestsAndKeepsServing) {
  Rig rig(start_sim({"--ph", "6.0", "--tds-ppm", "1200"}));
  auto& d = rig.start_hydrod();
  ASSERT_TRUE(d.wait_for([](const json& s) { return s["link"]["up"] == true; }, 30s));
  struct Case {
    std::string line;
    const char* code;
  };
  const std::vector<Case> cases = {
      {"{not json", "bad_request"},
      {"[1,2,3]", "bad_request"},
      {R"({"id":1,"cmd":"dose","pump":"ph_up","ms":"500"})", "bad_request"},
      {R"({"id":2,"cmd":"dose","pump":"ph_up","ms":5000000})", "bad_request"},
      {R"({"id":3,"cmd":"dose","pump":"acid","ms":500})", "bad_request"},
      {R"({"id":4,"cmd":"set_band","ph_min":"low"})", "bad_request"},
      {R"({"id":5,"cmd":"ack","alarm_id":999})", "refused"},
      {R"({"id":6,"cmd":"self_destruct"})", "unknown_command"},
      {R"({"id":7,"cmd":["status"]})", "bad_request"},
  };
  hydro::apptest::Client c(d.socket_path());
  for (const auto& tc : cases) {
    ASSERT_TRUE(c.send(tc.line + "\n"));
    auto r = c.reply();
    ASSERT_TRUE(r) << tc.line;
    EXPECT_EQ((*r)["ok"], false) << tc.line;
    EXPECT_EQ((*r)["error"]["code"], tc.code) << tc.line << " -> " << *r;
  }
  hydro::apptest::Client big(d.socket_path());
  big.send(std::string(10000, '{') + "\n");
  auto r = big.reply();
  ASSERT_TRUE(r);
  EXPECT_EQ((*r)["error"]["code"], "bad_request");
  EXPECT_TRUE(big.closed_by_server());
  // Still serving, on the old connection and on new ones, and nothing dosed.
  ASSERT_TRUE(c.send(R"({"id":8,"cmd":"status"})" "\n"));
  r = c.reply();
  ASSERT_TRUE(r);
  EXPECT_EQ((*r)["ok"], true);
  EXPECT_EQ(d.status()["link"]["up"], true);
  for (const char* pump : {"ph_up", "ph_down", "ab_mix", "water"})
    EXPECT_EQ(on_time_ms(rig.sim(), pump), 0) << pump;
  rig.stop_hydrod();
}

}  // namespace
