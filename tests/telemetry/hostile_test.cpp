// Issue 20, item 1, against a real hydrod and a real mosquitto: one MQTT or
// Blynk message with bytes that are not UTF-8 aborted hydrod (nlohmann
// type_error 316) on the reply or at the next state publish. Every entry
// point is tried with such bytes (MQTT, Blynk, the socket, text in the
// history, the log), and hydrod must stay up and answer with a named error.
#include "hydro/simtest/mega_sim.hpp"
#include "hydrod_process.hpp"
#include "support.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

namespace hydro::telemetry::test {
namespace {

using nlohmann::json;

const std::string kEuroPump = std::string(31, 'a') + "\xe2\x82\xac";  // "<31 x a>€"

// The next message on `topic` that satisfies `pred`.
std::optional<json> wait_for(Client& c, const std::string& topic,
                             const std::function<bool(const json&)>& pred,
                             std::chrono::seconds timeout = 20s) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    auto m = c.wait(topic, 1s);
    if (!m) continue;
    json j = json::parse((*m)->to_string());  // strict: a reply must be valid UTF-8
    if (pred(j)) return j;
  }
  return std::nullopt;
}

TEST(HostileUtf8, EveryEntryPointAnswersAndHydrodStaysUp) {
  Broker broker;
  TempDir root;
  const std::string port = std::to_string(broker.port());
  Client watcher(broker.url());
  watcher.subscribe("hydroctl/rack1/cmd/result");
  watcher.subscribe("hydroctl/rack1/state");
  watcher.subscribe("hydroctl/rack1/availability");
  watcher.subscribe("info/mcu");
  const json patch = {
      {"mqtt",
       {{"enabled", true},
        {"url", broker.url()},
        {"commands_enabled", true},
        {"state_interval_s", 1},
        {"state_min_interval_s", 0},
        {"reconnect_min_s", 1},
        {"reconnect_max_s", 1}}},
      {"blynk",
       {{"enabled", true},
        {"url", broker.url()},
        {"auth_token", "token"},
        {"interval_s", 1},
        {"sync_window_s", 0},
        {"reconnect_min_s", 1},
        {"reconnect_max_s", 1},
        {"controls", {{"dose_ab", {{"command", "dose_ms"}, {"pump", "ab_mix"}}}}}}}};
  // hydrod publishes its state after each reading: a Mega is needed.
  simtest::MegaSim sim(simtest::MegaSimOptions().with_speed(1).with_args(
      {"--ph", "6.0", "--tds-ppm", "1200", "--seed", "7"}));
  fs::create_directories(root.path / "d");
  fs::create_symlink(sim.pty_path(), root.path / "d" / "ttyMEGA");
  apptest::HydrodProcess d((root.path / "d").string(), patch);
  ASSERT_TRUE(watcher.wait("hydroctl/rack1/availability", 20s)) << d.log();
  ASSERT_TRUE(watcher.wait("info/mcu", 20s)) << d.log();
  ASSERT_TRUE(d.wait_for([](const json& s) { return s["link"]["up"] == true; }, 30s)) << d.log();

  // MQTT: the two repros, as it ran them.
  sh("bash -c \"printf '\\\\xff' | mosquitto_pub -h 127.0.0.1 -p " + port +
     " -t hydroctl/rack1/cmd -s\"");
  auto r = wait_for(watcher, "hydroctl/rack1/cmd/result", [](const json&) { return true; });
  ASSERT_TRUE(r) << d.log();
  EXPECT_EQ((*r)["error"]["code"], "bad_request") << *r;
  EXPECT_NE((*r)["error"]["message"].get<std::string>().find("last read: '\\xff'"),
            std::string::npos)
      << *r;
  sh("mosquitto_pub -h 127.0.0.1 -p " + port +
     " -t hydroctl/rack1/cmd -m '{\"cmd\":\"dose\",\"pump\":\"" + kEuroPump + "\",\"ms\":100}'");
  r = wait_for(watcher, "hydroctl/rack1/cmd/result", [](const json&) { return true; });
  ASSERT_TRUE(r) << d.log();
  EXPECT_EQ((*r)["error"]["code"], "bad_request") << *r;
  EXPECT_EQ((*r)["error"]["message"],
            "pump: must be one of ph_up, ph_down, ab_mix, got \"" + std::string(31, 'a') + "...\"");
  ASSERT_TRUE(d.running()) << d.log();

  // Blynk: junk on a control, then the next state publish (which carries it).
  for (const auto& w :
       {std::string("abc\xff"), std::string("1\nERROR forged line"), std::string("5\0", 2)})
    watcher.publish("downlink/ds/dose_ab", w);
  const auto st = wait_for(watcher, "hydroctl/rack1/state", [](const json& s) {
    const auto& c = s["telemetry"]["blynk"]["last_command"];
    return c.is_object() && c["datastream"] == "dose_ab" &&
           c["reply"]["error"]["message"] == "datastream dose_ab: value \"5\\x00\" is not a number";
  });
  ASSERT_TRUE(st) << d.log();
  ASSERT_TRUE(d.running()) << d.log();

  // The socket: bytes that are not UTF-8 and the cut name, answered by name.
  apptest::Client sock(d.socket_path());
  ASSERT_TRUE(sock.send("\xff\n"));
  auto a = sock.reply();  // strict parse: valid UTF-8
  ASSERT_TRUE(a);
  EXPECT_EQ((*a)["error"]["code"], "bad_request") << *a;
  EXPECT_NE((*a)["error"]["message"].get<std::string>().find("'\\xff'"), std::string::npos) << *a;
  ASSERT_TRUE(sock.send("{\"id\":1,\"cmd\":\"dose\",\"pump\":\"" + kEuroPump + "\",\"ms\":100}\n"));
  a = sock.reply();
  ASSERT_TRUE(a);
  EXPECT_EQ((*a)["error"]["code"], "bad_request") << *a;
  EXPECT_NE(
      (*a)["error"]["message"].get<std::string>().find("got \"" + std::string(31, 'a') + "...\""),
      std::string::npos)
      << *a;
  ASSERT_TRUE(sock.send(std::string("{\"id\":2,\"cmd\":\"status\"}\0{\"cmd\":\"pause\"}\n", 40)));
  a = sock.reply();
  ASSERT_TRUE(a);
  EXPECT_NE((*a)["error"]["message"].get<std::string>().find("NUL byte"), std::string::npos) << *a;

  // Text in the history that is not UTF-8 (written by another program):
  // the history reply still serialises.
  sh("sqlite3 -cmd '.timeout 10000' " + d.db_path() +
     " \"INSERT INTO alarms (code, message, raised_ms) VALUES ('x', CAST(X'616263FF0A' AS TEXT), "
     "CAST(strftime('%s','now') AS INTEGER) * 1000)\"");
  const json h = d.request({{"cmd", "history"}, {"kinds", {"alarms"}}});
  ASSERT_EQ(h["ok"], true) << h;
  bool found = false;
  for (const auto& al : h["result"]["alarms"])
    found = found || al.dump().find("abc\xef\xbf\xbd") != std::string::npos;
  EXPECT_TRUE(found) << h;

  ASSERT_TRUE(d.running()) << d.log();
  EXPECT_EQ(d.request({{"cmd", "status"}})["ok"], true);
  EXPECT_EQ(d.stop(), 0);

  // The log: valid UTF-8, no NUL, and no line forged by a payload.
  const std::string log = d.log();
  EXPECT_NO_THROW((void)json(log).dump());
  EXPECT_EQ(log.find('\0'), std::string::npos);
  EXPECT_EQ(log.find("\nERROR forged"), std::string::npos);
  EXPECT_NE(
      log.find("blynk: rejected command: datastream dose_ab: value \"1\\x0aERROR forged line\" "
               "is not a number"),
      std::string::npos)
      << log;
  EXPECT_NE(log.find("last read: '\\xff'"), std::string::npos) << log;
}

// Issue 20, item 2: 1,500 accepted MQTT set_band commands held hydrod's loop
// for 17.8 s, past the firmware's host timeout. Now they pass a rate limit
// (10 a second after a burst of 20) and the loop takes a few a turn: the
// rest are refused by name, and hydrod answers its socket throughout.
TEST(RemoteFlood, ABacklogOfCommandsIsRefusedByNameNotRunAndHydrodKeepsServing) {
  Broker broker;
  TempDir root;
  Client watcher(broker.url());
  watcher.subscribe("hydroctl/rack1/cmd/result");
  simtest::MegaSim sim(simtest::MegaSimOptions().with_speed(1).with_args(
      {"--ph", "6.0", "--tds-ppm", "1200", "--seed", "7"}));
  fs::create_directories(root.path / "d");
  fs::create_symlink(sim.pty_path(), root.path / "d" / "ttyMEGA");
  apptest::HydrodProcess d(
      (root.path / "d").string(),
      {{"mqtt", {{"enabled", true}, {"url", broker.url()}, {"commands_enabled", true}}}});
  ASSERT_TRUE(d.wait_for([](const json& s) { return s["telemetry"]["mqtt"]["connected"] == true; },
                         30s))
      << d.log();
  std::string lines;
  constexpr int kFlood = 1500;
  for (int i = 0; i < kFlood; ++i)
    lines += json{{"id", "f-" + std::to_string(i)},
                  {"cmd", "set_band"},
                  {"ph_min", 5.5 + (i % 2) * 0.1},
                  {"ph_max", 6.5}}
                 .dump() +
             "\n";
  const auto file = root.path / "flood.txt";
  std::ofstream(file) << lines;
  sh("mosquitto_pub -h 127.0.0.1 -p " + std::to_string(broker.port()) +
     " -q 1 -t hydroctl/rack1/cmd -l < " + file.string());
  int ok = 0, limited = 0, other = 0;
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  while (ok + limited + other < kFlood && std::chrono::steady_clock::now() < deadline) {
    auto m = watcher.wait("hydroctl/rack1/cmd/result", 2s);
    if (!m) continue;
    const json r = json::parse((*m)->to_string());
    if (r["ok"] == true)
      ++ok;
    else if (r["error"]["message"].get<std::string>().rfind("too many remote commands", 0) == 0)
      ++limited;
    else
      ++other;
  }
  ASSERT_TRUE(d.running()) << d.log();
  EXPECT_EQ(d.request({{"cmd", "status"}})["ok"], true);
  // The burst, and what the rate refilled while the flood was read.
  EXPECT_GE(ok, 20);
  EXPECT_LE(ok, 20 + 10 * 10) << "more ran than ten seconds of the rate allow";
  EXPECT_EQ(other, 0);
  // mosquitto queues at most 1,000 messages for a slow subscriber: the
  // watcher may miss some replies, not hydrod.
  EXPECT_GE(limited, 900) << ok << " ok, " << limited << " limited";
  EXPECT_EQ(d.stop(), 0);
}

}  // namespace
}  // namespace hydro::telemetry::test
