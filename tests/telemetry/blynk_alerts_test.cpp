// Alerts through Blynk (docs/alerts.md "Blynk"), end to end: a real hydrod
// against the real firmware in mega-sim publishes event/<code> through its
// Blynk link to a real mosquitto. While the broker is down the alert waits
// in the outbox (not connected: retried); once Blynk connects it arrives
// once, and `alerts_test` reports the publish.
#include "hydro/simtest/mega_sim.hpp"
#include "hydrod_process.hpp"
#include "support.hpp"

#include <gtest/gtest.h>

#include <iostream>

namespace hydro::telemetry::test {
namespace {

using nlohmann::json;

TEST(BlynkAlerts, AnAlarmWaitsForBlynkThenArrivesOnceAsItsEvent) {
  TempDir dir;
  Broker broker;
  // A persistent session: the broker keeps what the "cloud" subscribed to
  // across its own restart.
  Client cloud(broker.url(), ClientOptions{"blynk-alerts-cloud", "", "", ""});
  cloud.subscribe("event/#", 1);
  broker.stop();

  simtest::MegaSim sim(simtest::MegaSimOptions().with_speed(1).with_args(
      {"--ph", "6.0", "--tds-ppm", "1200", "--mix-tau-s", "2", "--seed", "7"}));
  fs::create_symlink(sim.pty_path(), dir.path / "ttyMEGA");
  sim.control({{"cmd", "fault"}, {"ph_probe", "disconnected"}});
  apptest::HydrodProcess d(dir.path.string(),
                           {{"mqtt", {{"device_id", "rack7"}}},
                            {"blynk",
                             {{"enabled", true},
                              {"url", broker.url()},
                              {"auth_token", "token"},
                              {"reconnect_min_s", 1},
                              {"reconnect_max_s", 1}}},
                            {"alerts", {{"channels", {{{"type", "blynk"}}}}}}});
  struct LogOnFailure {
    const apptest::HydrodProcess& d;
    ~LogOnFailure() {
      if (::testing::Test::HasFailure()) std::cerr << d.log();
    }
  } log_on_failure{d};
  json last;
  ASSERT_TRUE(d.wait_for(
      [](const json& s) {
        const auto& c = s["alerts"]["channels"][0];
        return c["queued"] == 1 && c["last_error"] == "Blynk is not connected";
      },
      30s, &last))
      << last.dump(2);

  broker.start();
  const auto event = cloud.wait("event/sensor_ph", 30s);
  ASSERT_TRUE(event) << broker.log();
  EXPECT_EQ((*event)->to_string().rfind("rack7: sensor_ph (critical): pH sensor", 0), 0u)
      << (*event)->to_string();
  ASSERT_TRUE(d.wait_for([](const json& s) { return s["alerts"]["channels"][0]["queued"] == 0; },
                         10s, &last))
      << last.dump(2);
  EXPECT_EQ(last["alerts"]["channels"][0]["sent"], 1);
  EXPECT_TRUE(cloud.drain("event/sensor_ph", 1500ms).empty());

  const auto test = d.request({{"cmd", "alerts_test"}, {"channel", "blynk"}});
  ASSERT_EQ(test["ok"], true) << test.dump(2);
  EXPECT_EQ(test["result"]["channels"][0]["outcome"], "accepted") << test.dump(2);
  EXPECT_EQ(test["result"]["channels"][0]["detail"], "published to Blynk");
  const auto t = cloud.wait("event/alert_test", 10s);
  ASSERT_TRUE(t);
  EXPECT_NE((*t)->to_string().find("rack7: test alert"), std::string::npos);
  EXPECT_EQ(d.stop(), 0);
}

}  // namespace
}  // namespace hydro::telemetry::test
