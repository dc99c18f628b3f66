// Alerts end to end: real hydrod against the real firmware in mega-sim, a
// pH probe pulled out by fault injection, a webhook receiver that is down
// (500) while hydrod is killed with SIGKILL and restarted, then back: the
// sensor_ph alert arrives exactly once, with code, severity and reservoir.
#include <gtest/gtest.h>

#include "e2e_rig.hpp"
#include "receivers.hpp"

namespace hydro::apptest {
namespace {

namespace at = hydro::alerts::test;

std::size_t raised_bodies(const at::HttpReceiver& rx, int status, const std::string& code) {
  std::size_t n = 0;
  for (const auto& r : rx.requests()) {
    const auto body = json::parse(r["body"].get<std::string>());
    n += r["status"] == status && body["kind"] == "raised" && body["code"] == code;
  }
  return n;
}

TEST(AlertsEndToEnd, AlarmArrivesOnceThroughAnOutageAndAKill) {
  at::Dir dir;
  at::HttpReceiver rx(dir);
  rx.mode("500");
  Rig rig(start_sim({"--ph", "6.0", "--tds-ppm", "1200"}));
  rig.sim().control({{"cmd", "fault"}, {"ph_probe", "disconnected"}});
  const json patch = {
      {"mqtt", {{"device_id", "rack7"}}},
      {"alerts", {{"channels", {{{"type", "webhook"}, {"url", rx.url("/hook")}}}}}}};
  auto& d = rig.start_hydrod(patch);
  json last;
  ASSERT_TRUE(d.wait_for(
      [](const json& s) {
        return s.contains("alerts") && s["alerts"]["channels"][0]["last_error"] == "HTTP 500";
      },
      30s, &last))
      << last.dump(2);
  EXPECT_TRUE(has_alarm(last, "sensor_ph"));
  EXPECT_EQ(last["alerts"]["channels"][0]["queued"], 1);
  d.signal(SIGKILL);
  auto& again = rig.start_hydrod(patch);
  rx.mode("200");
  ASSERT_TRUE(at::eventually([&] { return raised_bodies(rx, 200, "sensor_ph") >= 1; }, 20s));
  ASSERT_TRUE(again.wait_for(
      [](const json& s) { return s["alerts"]["channels"][0]["queued"] == 0; }, 10s, &last))
      << last.dump(2);
  std::this_thread::sleep_for(2s);
  EXPECT_EQ(raised_bodies(rx, 200, "sensor_ph"), 1u);
  for (const auto& r : rx.requests()) {
    const auto body = json::parse(r["body"].get<std::string>());
    if (body["kind"] != "raised") continue;
    EXPECT_EQ(body["reservoir"], "rack7");
    EXPECT_EQ(body["severity"], "critical");
  }
  rig.stop_hydrod();
}

}  // namespace
}  // namespace hydro::apptest
