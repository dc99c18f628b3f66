// A 60 s broker outage while events are published, with and without a
// restart of the publisher during the outage: every event arrives once, in order.
#include "hydro/telemetry/telemetry.hpp"
#include "support.hpp"

#include <gtest/gtest.h>

namespace hydro::telemetry::test {
namespace {

using nlohmann::json;

constexpr auto kOutage = 60s;

json event(int seq) {
  return {{"seq", seq}, {"time", "2024-05-01T10:00:00Z"}, {"type", "cycle"}, {"from", "mix"},
          {"to", "measure"}};
}

json mqtt_config(const Broker& b, int max_buffered = 10000) {
  return {{"enabled", true}, {"url", b.url()}, {"device_id", "t1"}, {"reconnect_min_s", 1},
          {"reconnect_max_s", 2}, {"max_buffered_events", max_buffered}};
}

// A subscriber whose session (and QoS 1 queue) the broker keeps across its
// own restart, so it misses nothing the publisher flushes on reconnect.
std::unique_ptr<Client> persistent_subscriber(const Broker& b) {
  auto c = std::make_unique<Client>(b.url(), ClientOptions{"outage-watcher", "", "", ""});
  c->subscribe("hydroctl/t1/event", 1);
  return c;
}

std::vector<int> seqs(Client& c, std::size_t want) {
  std::vector<int> out;
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  while (out.size() < want && std::chrono::steady_clock::now() < deadline)
    if (auto m = c.wait("hydroctl/t1/event", 2s)) out.push_back(json::parse((*m)->to_string())["seq"].get<int>());
  // Anything extra (a duplicate) would show up here.
  for (const auto& extra : c.drain("hydroctl/t1/event", 2s)) out.push_back(json::parse(extra)["seq"].get<int>());
  return out;
}

std::vector<int> range(int from, int to) {
  std::vector<int> v;
  for (int i = from; i <= to; ++i) v.push_back(i);
  return v;
}

TEST(TelemetryOutage, BrokerDownSixtySecondsLosesNoEvent) {
  Broker broker;
  TempDir state;
  auto sub = persistent_subscriber(broker);
  IoThread io;
  auto cfg = parse_config({{"mqtt", mqtt_config(broker)}});
  auto tel = io.run([&] {
    auto t = std::make_unique<Telemetry>(io.io, cfg, state.path, nullptr);
    t->start();
    return t;
  });
  ASSERT_TRUE(eventually([&] { return io.run([&] { return tel->health()["mqtt"]["connected"].get<bool>(); }); }));
  int seq = 0;
  for (; seq < 5; ) io.run([&] { tel->publish_event(event(++seq)); });
  ASSERT_EQ(seqs(*sub, 5), range(1, 5));

  broker.stop();
  const auto until = std::chrono::steady_clock::now() + kOutage;
  while (std::chrono::steady_clock::now() < until) {
    io.run([&] { tel->publish_event(event(++seq)); });  // returns at once: nothing blocks the loop
    std::this_thread::sleep_for(500ms);
  }
  const json during = io.run([&] { return tel->health()["mqtt"]; });
  EXPECT_FALSE(during["connected"].get<bool>());
  EXPECT_EQ(during["buffered"].get<int>(), seq - 5);
  EXPECT_TRUE(during["last_error"].is_string());

  broker.start();
  ASSERT_TRUE(eventually([&] { return io.run([&] { return tel->health()["mqtt"]["connected"].get<bool>(); }); }, 30s));
  for (int i = 0; i < 5; ++i) io.run([&] { tel->publish_event(event(++seq)); });
  EXPECT_EQ(seqs(*sub, static_cast<std::size_t>(seq - 5)), range(6, seq));
  ASSERT_TRUE(eventually([&] { return io.run([&] { return tel->health()["mqtt"]["buffered"].get<int>() == 0; }); }));
  EXPECT_EQ(io.run([&] { return tel->health()["mqtt"]["dropped"].get<int>(); }), 0);
  io.run([&] { tel.reset(); });
}

TEST(TelemetryOutage, PublisherRestartDuringTheOutageLosesNoEvent) {
  Broker broker;
  TempDir dir;
  write_file(dir.path / "config.json", json{{"mqtt", mqtt_config(broker)}}.dump());
  auto sub = persistent_subscriber(broker);
  auto first = std::make_unique<Probe>(dir.path / "config.json", dir.path / "state");
  ASSERT_TRUE(eventually([&] { return first->health()["mqtt"]["connected"].get<bool>(); }));
  int seq = 0;
  while (seq < 3) first->send({{"event", event(++seq)}});
  ASSERT_EQ(seqs(*sub, 3), range(1, 3));

  broker.stop();
  const auto start = std::chrono::steady_clock::now();
  while (seq < 20) first->send({{"event", event(++seq)}});
  EXPECT_EQ(first->health()["mqtt"]["buffered"], 17);  // handled, hence on disk
  first->kill9();  // no clean shutdown: only what paho persisted survives

  Probe second(dir.path / "config.json", dir.path / "state");
  while (std::chrono::steady_clock::now() - start < kOutage) {
    second.send({{"event", event(++seq)}});
    std::this_thread::sleep_for(1s);
  }
  broker.start();
  ASSERT_TRUE(eventually([&] { return second.health()["mqtt"]["connected"].get<bool>(); }, 30s));
  for (int i = 0; i < 3; ++i) second.send({{"event", event(++seq)}});
  EXPECT_EQ(seqs(*sub, static_cast<std::size_t>(seq - 3)), range(4, seq));
}

// Drop-newest: what was buffered first is kept and delivered as one unbroken
// run, the reconnect's availability/discovery burst evicts nothing, and
// events flow again once the buffer has drained.
TEST(TelemetryOutage, FullBufferRefusesTheNewestAndCountsThem) {
  constexpr int kBound = 10;
  constexpr int kExtra = 5;
  Broker broker;
  TempDir state;
  auto sub = persistent_subscriber(broker);
  IoThread io;
  auto cfg = parse_config({{"mqtt", mqtt_config(broker, kBound)}});
  auto tel = io.run([&] {
    auto t = std::make_unique<Telemetry>(io.io, cfg, state.path, nullptr);
    t->start();
    return t;
  });
  ASSERT_TRUE(eventually([&] { return io.run([&] { return tel->health()["mqtt"]["connected"].get<bool>(); }); }));
  broker.stop();
  ASSERT_TRUE(eventually([&] { return !io.run([&] { return tel->health()["mqtt"]["connected"].get<bool>(); }); }));
  io.run([&] {
    for (int i = 1; i <= kBound + kExtra; ++i) tel->publish_event(event(i));
  });
  const json full = io.run([&] { return tel->health()["mqtt"]; });
  EXPECT_EQ(full["buffered"], kBound);
  EXPECT_EQ(full["dropped"], kExtra);

  broker.start();
  EXPECT_EQ(seqs(*sub, kBound), range(1, kBound));
  ASSERT_TRUE(eventually([&] { return io.run([&] { return tel->health()["mqtt"]["buffered"].get<int>() == 0; }); }));
  io.run([&] { tel->publish_event(event(kBound + kExtra + 1)); });
  EXPECT_EQ(seqs(*sub, 1), std::vector<int>{kBound + kExtra + 1});
  EXPECT_EQ(io.run([&] { return tel->health()["mqtt"]["dropped"].get<int>(); }), kExtra);
  io.run([&] { tel.reset(); });
}

}  // namespace
}  // namespace hydro::telemetry::test
