// End to end: a real hydrod dosing an acid, weak reservoir in mega-sim (the
// real firmware) while its MQTT broker, a real mosquitto, is down for 60 s.
// Control must not notice the outage, and once the broker is back a real
// subscriber must get every event of the run, in seq order, none twice, each
// payload as the daemon recorded it; and the doses among them must be the
// ones mega-sim's relays actually ran (its relay log, an independent record).
#include "hydro/simtest/mega_sim.hpp"
#include "hydrod_process.hpp"
#include "support.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <map>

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
std::vector<json> history_events(const apptest::HydrodProcess& d) {
  const auto r = d.request({{"cmd", "history"}, {"kinds", {"events"}}});
  if (r["ok"] != true) throw std::runtime_error("history failed: " + r.dump());
  return r["result"]["events"].get<std::vector<json>>();
}

std::vector<std::int64_t> history_seqs(const apptest::HydrodProcess& d) {
  std::vector<std::int64_t> seqs;
  for (const auto& e : history_events(d)) seqs.push_back(e["seq"].get<std::int64_t>());
  return seqs;
}

// One relay on-time as the simulated board saw its pin: from mega-sim's event
// log, cycle exact, knowing nothing of the daemon or of MQTT.
struct RelayPulse {
  std::string pump;
  double on_ms;
};

std::vector<RelayPulse> relay_pulses(simtest::MegaSim& sim) {
  const auto log = sim.events(0);
  if (log.empty() || log.front()["seq"] != 0)
    throw std::runtime_error("mega-sim's event log no longer starts at seq 0");
  std::map<std::string, double> on_since_s;
  std::vector<RelayPulse> pulses;
  for (const auto& e : log) {
    if (e["kind"] != "relay") continue;
    const auto pump = e["relay"].get<std::string>();
    if (e["on"] == true) {
      on_since_s[pump] = e["t_s"].get<double>();
    } else if (const auto it = on_since_s.find(pump); it != on_since_s.end()) {
      pulses.push_back({pump, (e["t_s"].get<double>() - it->second) * 1000.0});
      on_since_s.erase(it);
    }
  }
  if (!on_since_s.empty()) throw std::runtime_error("a relay is still on: " + on_since_s.begin()->first);
  return pulses;
}

std::vector<json> of_type(const std::vector<json>& events, const std::string& type) {
  std::vector<json> out;
  for (const auto& e : events)
    if (e["type"] == type) out.push_back(e);
  return out;
}

std::size_t doses_in_history(const apptest::HydrodProcess& d) {
  const auto r = d.request({{"cmd", "history"}, {"kinds", {"doses"}}});
  if (r["ok"] != true) throw std::runtime_error("history failed: " + r.dump());
  return r["result"]["doses"].size();
}

// The doses among the received events are the ones the relays ran, in
// order: the pump, and for a pulse that ran to its end, its length within the
// MCU's millisecond tick. A dose the daemon forgot to record or publish, or
// one it published but never ran, shows here.
void expect_doses_ran_as_published(const std::vector<json>& received,
                                   const std::vector<RelayPulse>& pulses) {
  const auto started = of_type(received, "dose_started");
  const auto finished = of_type(received, "dose_finished");
  ASSERT_EQ(started.size(), pulses.size());
  ASSERT_EQ(finished.size(), pulses.size());
  for (std::size_t i = 0; i < pulses.size(); ++i) {
    SCOPED_TRACE("dose " + std::to_string(i) + ": " + started[i].dump());
    EXPECT_EQ(started[i]["pump"], pulses[i].pump);
    EXPECT_EQ(finished[i]["dose_id"], started[i]["dose_id"]);
    EXPECT_EQ(finished[i]["pump"], pulses[i].pump);
    const double asked_ms = started[i]["pulse_ms"].get<double>();
    if (finished[i]["outcome"] == "done") {
      EXPECT_NEAR(asked_ms, pulses[i].on_ms, 2.0);
      EXPECT_NEAR(finished[i]["pulse_ms"].get<double>(), pulses[i].on_ms, 2.0);
    } else {
      // Only the pause at the end may cut a pulse short.
      EXPECT_EQ(finished[i]["outcome"], "interrupted");
      EXPECT_EQ(i + 1, pulses.size());
      EXPECT_LE(pulses[i].on_ms, asked_ms + 2.0);
    }
  }
}

// Stops dosing so that the relay log and the events end together: pause (a
// pulse still running is stopped and reported), then wait for the relays.
::testing::AssertionResult pause_until_the_relays_are_off(const apptest::HydrodProcess& d,
                                                          simtest::MegaSim& sim) {
  if (d.request({{"cmd", "pause"}})["ok"] != true) return ::testing::AssertionFailure() << "pause refused";
  json last;
  if (!d.wait_for([](const json& s) { return s["cycle"]["state"] == "paused"; }, 30s, &last))
    return ::testing::AssertionFailure() << "not paused: " << last.dump(2);
  const auto relays_off = [&] {
    for (const auto& [pump, on] : sim.state()["relays"].items())
      if (on == true) return false;
    return true;
  };
  for (int i = 0; i < 40 && !relays_off(); ++i) std::this_thread::sleep_for(250ms);
  if (!relays_off()) return ::testing::AssertionFailure() << "a relay stays on: " << sim.state();
  std::this_thread::sleep_for(1s);  // the DONE or STOP reply reaches hydrod's history
  return ::testing::AssertionSuccess();
}

bool mqtt_connected(const json& status) {
  return status.contains("telemetry") && status["telemetry"]["mqtt"]["connected"] == true;
}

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
  std::vector<json> received;
  auto first = sub.wait(kEventTopic, 30s);
  ASSERT_TRUE(first);
  received.push_back(json::parse((*first)->to_string()));
  auto seq = [](const json& e) { return e["seq"].get<std::int64_t>(); };
  // Take what is in flight and let its acknowledgements reach the broker:
  // a message delivered but not yet acknowledged when the broker stops is
  // delivered again after its restart (QoS 1), which is the broker's doing,
  // not hydrod's.
  for (const auto& m : sub.drain(kEventTopic, 1s)) received.push_back(json::parse(m));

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
  ASSERT_TRUE(pause_until_the_relays_are_off(d, sim));
  const std::int64_t last_seq = history_seqs(d).back();
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  while (seq(received.back()) < last_seq && std::chrono::steady_clock::now() < deadline)
    if (auto m = sub.wait(kEventTopic, 2s)) received.push_back(json::parse((*m)->to_string()));
  // Anything extra, a duplicate above all, would show up here.
  for (const auto& extra : sub.drain(kEventTopic, 2s)) received.push_back(json::parse(extra));

  // What arrived is exactly the daemon's history from its start: ascending,
  // no gap, nothing twice, every payload as recorded, and it reaches past the
  // outage. The very first event (starting -> link_down) comes before the
  // MQTT client exists; hydrod publishes it from the history once MQTT runs.
  const auto all = history_events(d);
  ASSERT_GE(all.size(), 2u);
  EXPECT_EQ(seq(received.front()), seq(all[0])) << "events at the start were never published";
  std::vector<json> expected;
  for (const auto& e : all)
    if (seq(e) >= seq(received.front()) && seq(e) <= seq(received.back())) expected.push_back(e);
  ASSERT_EQ(received.size(), expected.size());
  for (std::size_t i = 0; i < received.size(); ++i)
    EXPECT_EQ(received[i], expected[i]) << "event " << i;
  EXPECT_GE(seq(received.back()), last_outage_seq);
  EXPECT_LE(seq(received.front()), seqs_at_stop.back());

  const auto pulses = relay_pulses(sim);
  ASSERT_GT(pulses.size(), 1u);
  expect_doses_ran_as_published(received, pulses);
  std::cout << "outage: " << seqs_at_restart.size() - seqs_at_stop.size() << " events (seq "
            << seqs_at_stop.back() + 1 << ".." << last_outage_seq << "), "
            << doses_in_history(d) - doses_at_stop << " doses since the broker stopped; "
            << received.size() << " events received in order, " << pulses.size()
            << " doses matching mega-sim's relay log\n";
  EXPECT_EQ(d.stop(), 0);
}

}  // namespace
}  // namespace hydro::telemetry::test
