// Probe health end to end: a real hydrod on the real firmware in mega-sim.
// A worn electrode (--ph-slope-pct) calibrated in two buffers raises
// probe_worn with its slope in the status; a probe whose reading jumps
// against a pH Down dose (set ph_offset while it mixes) raises
// probe_suspect, which holds both pH pumps until acknowledged.
#include <gtest/gtest.h>

#include <thread>

#include "e2e_rig.hpp"

namespace hydro::apptest {
namespace {

bool contains(const json& list, const char* value) {
  return std::find(list.begin(), list.end(), value) != list.end();
}

TEST(ProbeHealthEndToEnd, AWornElectrodeRaisesProbeWornAtCalibration) {
  Rig rig(start_sim({"--ph", "7.0", "--tds-ppm", "1200", "--ph-slope-pct", "80"}));
  auto& d = rig.start_hydrod({{"control", {{"ph_min", 3.0}, {"ph_max", 9.0}}}});
  ASSERT_TRUE(d.wait_for([](const json& s) { return s["link"]["up"] == true; }, 30s));
  calibration_point(d, 7.0);
  rig.sim().control({{"cmd", "set"}, {"ph", 4.0}});
  // The worn electrode reads 4.6 in the pH 4 buffer; the point waits for the
  // raw window to hold only readings from it.
  ASSERT_TRUE(d.wait_for([](const json& s) { return s["ph"].is_number() && s["ph"] < 5.0; }, 20s));
  std::this_thread::sleep_for(4s);
  calibration_point(d, 4.0);
  const auto saved = d.request({{"cmd", "calibrate"}, {"sensor", "ph"}, {"action", "save"}});
  ASSERT_EQ(saved["ok"], true) << saved.dump();
  json last;
  EXPECT_TRUE(d.wait_for([](const json& s) { return has_alarm(s, "probe_worn"); }, 20s, &last))
      << last.dump(2);
  const auto& ph = last["probe_health"]["ph"];
  EXPECT_NEAR(ph["slope_pct"].get<double>(), 80.0, 3.0) << ph;
  EXPECT_EQ(ph["temperature_assumed"], false) << ph;
  EXPECT_NEAR(ph["temperature_c"].get<double>(), 25.0, 1.0) << ph;
  EXPECT_TRUE(ph["calibrated_at"].is_string());
  // The alarm is in the history and, like every alarm, an event.
  const auto h = d.request({{"cmd", "history"}, {"kinds", {"alarms", "events"}}});
  bool in_alarms = false, in_events = false;
  for (const auto& a : h["result"]["alarms"]) in_alarms = in_alarms || a["code"] == "probe_worn";
  for (const auto& e : h["result"]["events"]) in_events = in_events || e.value("code", "") == "probe_worn";
  EXPECT_TRUE(in_alarms && in_events) << h.dump(2);
  rig.stop_hydrod();
}

TEST(ProbeHealthEndToEnd, AReadingAgainstTheDoseHoldsPhDosingUntilAcked) {
  Rig rig(start_sim({"--ph", "7.6", "--tds-ppm", "1200"}));
  auto& d = rig.start_hydrod({{"control", {{"mix_s", 15}}}});
  json last;
  ASSERT_TRUE(d.wait_for([](const json& s) { return s["today"]["ph_down"]["ms"] > 0; }, 90s, &last))
      << last.dump(2);
  // While the dose mixes, the probe's reading jumps 2.4 pH up (under the spike limit).
  rig.sim().control({{"cmd", "set"}, {"ph_offset", -2.4}});
  EXPECT_TRUE(d.wait_for([](const json& s) { return has_alarm(s, "probe_suspect"); }, 60s, &last))
      << last.dump(2);
  EXPECT_TRUE(contains(last["locked_out"], "ph_up")) << last["locked_out"];
  EXPECT_TRUE(contains(last["locked_out"], "ph_down")) << last["locked_out"];
  EXPECT_FALSE(contains(last["locked_out"], "ab_mix")) << last["locked_out"];
  std::this_thread::sleep_for(2s);
  const double held = on_time_ms(rig.sim(), "ph_down");
  std::this_thread::sleep_for(25s);
  EXPECT_EQ(on_time_ms(rig.sim(), "ph_down"), held) << "no pH dose while probe_suspect is open";
  std::int64_t id = 0;
  ASSERT_TRUE(d.wait_for(
      [&id](const json& s) {
        for (const auto& a : s["alarms"])
          if (a["code"] == "probe_suspect") id = a["id"].get<std::int64_t>();
        return id > 0;
      },
      10s, &last))
      << last.dump(2);
  EXPECT_EQ(d.request({{"cmd", "ack"}, {"alarm_id", id}})["ok"], true);
  EXPECT_TRUE(d.wait_for([](const json& s) { return !has_alarm(s, "probe_suspect") && s["locked_out"].empty(); },
                         10s, &last))
      << last.dump(2);
  rig.stop_hydrod();
}

}  // namespace
}  // namespace hydro::apptest
