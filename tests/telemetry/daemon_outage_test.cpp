// End to end: a real hydrod dosing an acid, weak reservoir in mega-sim (the
// real firmware) while its MQTT broker, a real mosquitto, is down for 60 s.
// Control must not notice the outage, and once the broker is back a real
// subscriber must get every event of the outage, in seq order, none twice.
#include "hydro/simtest/mega_sim.hpp"
#include "hydrod_process.hpp"
#include "support.hpp"

#include <gtest/gtest.h>

#include <iostream>

namespace hydro::telemetry::test {
namespace {

using nlohmann::json;

constexpr auto kOutage = 60s;
const std::string kEventTopic = "hydroctl/e2e/event";

double total_on_time_ms(simtest::MegaSim& sim) {
  const json state = sim.state();
  double ms = 0;
  for (const auto& [pump, on_ms] : state["on_time_ms"].items()) ms += on_ms.get<double>();
  return ms;
}

// The daemon's own record of every event it emitted, ascending seq.
std::vector<std::int64_t> history_seqs(const apptest::HydrodProcess& d) {
  const auto r = d.request({{"cmd", "history"}, {"kinds", {"events"}}});
  if (r["ok"] != true) throw std::runtime_error("history failed: " + r.dump());
  std::vector<std::int64_t> seqs;
  for (const auto& e : r["result"]["events"]) seqs.push_back(e["seq"].get<std::int64_t>());
  return seqs;
}

std::size_t doses_in_history(const apptest::HydrodProcess& d) {
  const auto r = d.request({{"cmd", "history"}, {"kinds", {"doses"}}});
  if (r["ok"] != true) throw std::runtime_error("history failed: " + r.dump());
  return r["result"]["doses"].size();
}

bool mqtt_connected(const json& status) {
  return status.contains("telemetry") && status["telemetry"]["mqtt"]["connected"] == true;
}

std::int64_t seq_of(const std::string& payload) { return json::parse(payload)["seq"].get<std::int64_t>(); }

// Prints hydrod's log when the test failed, however it left.
struct LogOnFailure {
  const apptest::HydrodProcess& d;
  ~LogOnFailure() {
    if (::testing::Test::HasFailure()) std::cerr << d.log();
  }
};

TEST(DaemonOutage, BrokerDownSixtySecondsWhileDosingLosesNoEvent) {
  TempDir dir;
  Broker broker;
  // A persistent session: the broker keeps its QoS 1 queue across its own restart.
  Client sub(broker.url(), ClientOptions{"daemon-outage-watcher", "", "", ""});
  sub.subscribe(kEventTopic, 1);

  simtest::MegaSim sim(simtest::MegaSimOptions().with_speed(1).with_args(
      {"--ph", "4.5", "--tds-ppm", "300", "--mix-tau-s", "2", "--seed", "7"}));
  fs::create_symlink(sim.pty_path(), dir.path / "ttyMEGA");
  apptest::HydrodProcess d(dir.path.string(),
                           {{"mqtt",
                             {{"enabled", true},
                              {"url", broker.url()},
                              {"device_id", "e2e"},
                              {"reconnect_min_s", 1},
                              {"reconnect_max_s", 2},
                              {"homeassistant", {{"enabled", false}}}}}});
  const LogOnFailure log_on_failure{d};
  json last;
  ASSERT_TRUE(d.wait_for(mqtt_connected, 30s, &last)) << last.dump(2);

  // Events flow before the outage.
  std::vector<std::int64_t> received;
  auto first = sub.wait(kEventTopic, 30s);
  ASSERT_TRUE(first);
  received.push_back(seq_of((*first)->to_string()));

  broker.stop();
  const auto seqs_at_stop = history_seqs(d);
  const double on_ms_at_stop = total_on_time_ms(sim);
  const std::size_t doses_at_stop = doses_in_history(d);
  std::this_thread::sleep_for(kOutage);
  const auto seqs_at_restart = history_seqs(d);
  const json during = d.status();
  EXPECT_FALSE(mqtt_connected(during)) << during["telemetry"];

  // Control went on: the firmware ran the pumps and the daemon recorded doses.
  EXPECT_GT(total_on_time_ms(sim), on_ms_at_stop) << sim.state();
  EXPECT_GT(doses_in_history(d), doses_at_stop);
  ASSERT_FALSE(seqs_at_stop.empty());
  ASSERT_GT(seqs_at_restart.size(), seqs_at_stop.size()) << "no event during the outage";
  const std::int64_t last_outage_seq = seqs_at_restart.back();

  broker.start();
  ASSERT_TRUE(d.wait_for(mqtt_connected, 30s, &last)) << last.dump(2);
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  while (received.back() < last_outage_seq && std::chrono::steady_clock::now() < deadline)
    if (auto m = sub.wait(kEventTopic, 2s)) received.push_back(seq_of((*m)->to_string()));
  // Anything extra, a duplicate above all, would show up here.
  for (const auto& extra : sub.drain(kEventTopic, 2s)) received.push_back(seq_of(extra));

  // What arrived is exactly the daemon's history over the same seq range:
  // ascending, no gap, nothing twice, and it reaches past the outage.
  const auto all = history_seqs(d);
  std::vector<std::int64_t> expected;
  for (const auto s : all)
    if (s >= received.front() && s <= received.back()) expected.push_back(s);
  EXPECT_EQ(received, expected);
  EXPECT_GE(received.back(), last_outage_seq);
  EXPECT_LE(received.front(), seqs_at_stop.back());
  std::cout << "outage: " << seqs_at_restart.size() - seqs_at_stop.size() << " events (seq "
            << seqs_at_stop.back() + 1 << ".." << last_outage_seq << "), "
            << doses_in_history(d) - doses_at_stop << " doses since the broker stopped, "
            << received.size() << " events received in order\n";
  EXPECT_EQ(d.stop(), 0);
}

}  // namespace
}  // namespace hydro::telemetry::test
