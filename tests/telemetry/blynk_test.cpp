// Blynk against local mosquittos set up like Blynk's endpoint: TLS, user
// "device", the auth token as password.
#include "hydro/app/requests.hpp"
#include "hydro/common/reply.hpp"
#include "hydro/telemetry/blynk_diag.hpp"
#include "hydro/telemetry/telemetry.hpp"
#include "support.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <mutex>
#include <thread>

namespace hydro::telemetry::test {
namespace {

using nlohmann::json;

constexpr const char* kToken = "Abc123TokenXyz";

TEST(TelemetryBlynk, InfoValuesControlsAndRedirect) {
  TempDir dir;
  Certs certs(dir.path);
  const BrokerOptions opts{true, &certs, {{"device", kToken}, {"cloud", "c"}}};
  Broker first(opts);
  Broker second(opts);
  // The "cloud" side: sees what the device publishes, writes downlinks.
  Client cloud(first.url(), {"", "cloud", "c", certs.ca.string()});
  cloud.subscribe("info/mcu");
  cloud.subscribe("batch_ds");

  std::mutex mu;
  std::vector<json> calls;
  // The dispatcher's parse as hydrod runs it for a remote command.
  CommandHandler handler = [&](const json& req) {
    const auto parsed = app::parse_request(req, 0, app::Origin{true, 60000, 100});
    if (!parsed.command) return error_reply(parsed.id, parsed.error_code, parsed.error_message);
    std::lock_guard lk(mu);
    calls.push_back(req);
    return json{{"id", req["id"]}, {"ok", true}, {"result", json::object()}};
  };
  auto call_count = [&] {
    std::lock_guard lk(mu);
    return calls.size();
  };
  const auto cfg =
      parse_config({{"blynk",
                     {{"enabled", true},
                      {"url", first.url()},
                      {"auth_token", kToken},
                      {"template_id", "TMPL123"},
                      {"interval_s", 1},
                      {"reconnect_min_s", 1},
                      {"reconnect_max_s", 2},
                      {"tls", {{"ca_file", certs.ca.string()}}},
                      {"sync_window_s", 0},
                      {"datastreams", {{"ph", "/ph"}, {"tds", "/tds_ppm"}, {"paused", "/paused"}}},
                      {"controls",
                       {{"pause", {{"command", "pause"}}},
                        {"dose_up", {{"command", "dose_ms"}, {"pump", "ph_up"}}}}}}}});
  IoThread io;
  auto tel = io.run([&] {
    auto t = std::make_unique<Telemetry>(io.io, cfg, dir.path / "state", handler);
    t->start();
    t->publish_state({{"ph", 6.2}, {"tds_ppm", nullptr}, {"paused", false}});
    return t;
  });

  auto info = cloud.wait("info/mcu");
  ASSERT_TRUE(info) << first.log();
  const json mcu = json::parse((*info)->to_string());
  EXPECT_EQ(mcu["tmpl"], "TMPL123");
  EXPECT_EQ(mcu["type"], "TMPL123");
  EXPECT_TRUE(mcu["ver"].is_string());
  EXPECT_TRUE(mcu["build"].is_string());

  auto batch = cloud.wait("batch_ds");
  ASSERT_TRUE(batch);
  EXPECT_EQ(json::parse((*batch)->to_string()), (json{{"ph", 6.2}, {"paused", 0}}));

  // Control writes: valid ones reach the dispatcher, bad ones do not.
  cloud.publish("downlink/ds/dose_up", "500");
  ASSERT_TRUE(eventually([&] { return call_count() == 1; }));
  EXPECT_EQ(calls[0], (json{{"id", "blynk-dose_up"}, {"cmd", "dose"}, {"pump", "ph_up"}, {"ms", 500}}));
  for (const char* bad : {"abc", "999999", "500.5", ""}) cloud.publish("downlink/ds/dose_up", bad);
  cloud.publish("downlink/ds/pause", "1");
  ASSERT_TRUE(eventually([&] { return call_count() == 2; }));
  EXPECT_EQ(calls[1]["cmd"], "pause");
  cloud.publish("downlink/ds/unmapped", "1");
  const json h = io.run([&] { return tel->health(); });
  EXPECT_EQ(h["commands"]["rejected"], 4);
  EXPECT_EQ(call_count(), 2u);
  EXPECT_EQ(h["blynk"]["connected"], true);

  // Redirect to the second broker.
  Client cloud2(second.url(), {"", "cloud", "c", certs.ca.string()});
  cloud2.subscribe("info/mcu");
  cloud2.subscribe("batch_ds");
  cloud.publish("downlink/redirect", "mqtts://127.0.0.1:" + std::to_string(second.port()));
  ASSERT_TRUE(cloud2.wait("info/mcu")) << second.log();
  ASSERT_TRUE(cloud2.wait("batch_ds"));
  EXPECT_EQ(io.run([&] { return tel->health()["blynk"]["server"].get<std::string>(); }),
            "ssl://127.0.0.1:" + std::to_string(second.port()));
  io.run([&] { tel.reset(); });
}

// A Boolean datastream gets true/false, the others 0/1 as before; the
// keep-alive is Blynk's 45 s; downlink/diag is logged, bounded, and changes
// nothing (no command, no error counted).
TEST(TelemetryBlynk, BooleanDatastreamsKeepaliveAndDiagnostics) {
  TempDir dir;
  Certs certs(dir.path);
  Broker broker({true, &certs, {{"device", kToken}, {"cloud", "c"}}});
  Client cloud(broker.url(), {"", "cloud", "c", certs.ca.string()});
  cloud.subscribe("batch_ds");
  std::atomic<int> handled = 0;
  CommandHandler handler = [&](const json& req) {
    ++handled;
    return json{{"id", req["id"]}, {"ok", true}, {"result", json::object()}};
  };
  const auto cfg = parse_config(
      {{"blynk",
        {{"enabled", true}, {"url", broker.url()}, {"auth_token", kToken}, {"interval_s", 1},
         {"tls", {{"ca_file", certs.ca.string()}}},
         {"datastreams", {{"paused", {{"pointer", "/paused"}, {"type", "boolean"}}},
                          {"alarm", "/alarm_active"}, {"ph", "/ph"}}},
         {"controls", {{"pause", {{"command", "pause"}}}}}}}});
  IoThread io;
  auto tel = io.run([&] {
    auto t = std::make_unique<Telemetry>(io.io, cfg, dir.path / "state", handler);
    t->start();
    t->publish_state({{"ph", 6.2}, {"paused", true}, {"alarm_active", false}});
    return t;
  });
  auto batch = cloud.wait("batch_ds");
  ASSERT_TRUE(batch) << broker.log();
  const json b = json::parse((*batch)->to_string());
  EXPECT_EQ(b, (json{{"paused", true}, {"alarm", 0}, {"ph", 6.2}}));
  EXPECT_TRUE(b["paused"].is_boolean());
  EXPECT_NE(broker.log().find("k45, u'device'"), std::string::npos) << broker.log();

  cloud.publish("downlink/diag", R"({"level":"error","msg":"Datastream 'x' not found"})");
  ASSERT_TRUE(eventually([&] {
    return io.run([&] { return tel->health()["blynk"]["last_diag"]; }) ==
           json{{"level", "error"}, {"text", "Datastream 'x' not found"}};
  }));
  // A flood, with junk among it: at most kDiagBurst lines a window are
  // logged, the rest counted; the link and the commands are untouched.
  const int flood = 300;
  for (int i = 0; i < flood; ++i)
    cloud.publish("downlink/diag", i % 3 ? "flood " + std::to_string(i) : std::string("\x00\xff{\n", 4));
  cloud.publish("downlink/diag", "last one");
  json h;
  ASSERT_TRUE(eventually([&] {
    h = io.run([&] { return tel->health(); });
    return h["blynk"]["last_diag"]["text"] == "last one";
  })) << h;
  EXPECT_EQ(h["blynk"]["diag_not_logged"], flood + 2 - kDiagBurst) << h;
  EXPECT_EQ(h["blynk"]["last_diag"]["level"], "warning");
  EXPECT_EQ(h["blynk"]["connected"], true);
  EXPECT_EQ(h["commands"]["accepted"], 0);
  EXPECT_EQ(h["commands"]["rejected"], 0);
  EXPECT_EQ(handled, 0);
  io.run([&] { tel.reset(); });
}

// Blynk on a plain mosquitto (user "device", the token as password) beside
// MQTT, the dispatcher's parse as hydrod runs it behind; counts the commands
// that reach it.
struct BlynkRig {
  explicit BlynkRig(double sync_window_s) {
    cloud.subscribe("info/mcu");
    cloud.subscribe("batch_ds");
    mqtt.subscribe("hydroctl/t1/state");
    cfg = parse_config(
        {{"mqtt",
          {{"enabled", true},
           {"url", broker.url()},
           {"device_id", "t1"},
           {"username", "cloud"},
           {"password", "c"},
           {"reconnect_min_s", 1},
           {"reconnect_max_s", 1},
           {"state_min_interval_s", 0}}},
         {"blynk",
          {{"enabled", true},
           {"url", broker.url()},
           {"auth_token", kToken},
           {"interval_s", 1},
           {"reconnect_min_s", 1},
           {"reconnect_max_s", 1},
           {"sync_window_s", sync_window_s},
           {"datastreams", {{"paused", "/paused"}}},
           {"controls", {{"dose_ab", {{"command", "dose_ms"}, {"pump", "ab_mix"}}}}}}}});
  }
  ~BlynkRig() {
    if (tel) io.run([&] { tel.reset(); });
  }
  void start() {
    tel = io.run([&] {
      auto t = std::make_unique<Telemetry>(io.io, cfg, dir.path / "state", [&](const json& req) {
        const auto parsed = app::parse_request(req, 0, app::Origin{true, 60000, 100});
        if (!parsed.command) return error_reply(parsed.id, parsed.error_code, parsed.error_message);
        ++doses;
        return json{{"id", req["id"]}, {"ok", true}, {"result", json::object()}};
      });
      t->start();
      t->publish_state({{"paused", false}});
      return t;
    });
    if (!cloud.wait("info/mcu")) throw std::runtime_error("Blynk did not connect: " + broker.log());
  }
  void stop() {
    io.run([&] { tel.reset(); });
  }
  json health() {
    return io.run([&] { return tel->health(); });
  }
  // The reply of the next control write handled after `before` commands.
  json next_reply(std::int64_t before) {
    json h;
    if (!eventually([&] {
          h = health();
          return h["commands"]["accepted"].get<std::int64_t>() +
                     h["commands"]["rejected"].get<std::int64_t>() >
                 before;
        }))
      throw std::runtime_error("no control write handled: " + h.dump());
    return h["blynk"]["last_command"]["reply"];
  }
  std::int64_t handled() {
    const json h = health()["commands"];
    return h["accepted"].get<std::int64_t>() + h["rejected"].get<std::int64_t>();
  }
  TempDir dir;
  Broker broker{{false, nullptr, {{"device", kToken}, {"cloud", "c"}}}};
  // A persistent session: its subscriptions outlive a broker restart.
  Client cloud{broker.url(), {"cloud-" + std::to_string(broker.port()), "cloud", "c", ""}};
  Client mqtt{broker.url(), {"", "cloud", "c", ""}};
  TelemetryConfig cfg;
  IoThread io;
  std::unique_ptr<Telemetry> tel;
  std::atomic<int> doses = 0;
};

// Issue 20, item 1: "abc\xff" on a control's downlink killed hydrod at the
// next state publish (the error, echoed raw, is in the state's telemetry).
TEST(TelemetryBlynk, HostileBytesOnAControlGetAnErrorAndTheStateIsStillPublished) {
  BlynkRig rig(0);
  rig.start();
  const std::string writes[] = {"abc\xff", std::string("5\0", 2), "1\nERROR forged", "\xe2\x82"};
  for (const auto& w : writes) {
    const auto before = rig.handled();
    rig.cloud.publish("downlink/ds/dose_ab", w);
    const json r = rig.next_reply(before);
    EXPECT_EQ(r["error"]["code"], "bad_request") << r;
    const auto m = r["error"]["message"].get<std::string>();
    EXPECT_NO_THROW((void)r.dump()) << m;  // valid UTF-8 at the source
    EXPECT_EQ(m.find_first_of(std::string("\n\0", 2)), std::string::npos) << m;
  }
  EXPECT_EQ(rig.health()["blynk"]["last_command"]["reply"]["error"]["message"],
            "datastream dose_ab: value \"\\xe2\\x82\" is not a number");
  rig.mqtt.drain("hydroctl/t1/state", 200ms);
  rig.io.run([&] { rig.tel->publish_state({{"paused", true}, {"telemetry", rig.tel->health()}}); });
  const auto st = rig.mqtt.wait("hydroctl/t1/state");
  ASSERT_TRUE(st);
  const json state = json::parse((*st)->to_string());
  EXPECT_EQ(state["telemetry"]["blynk"]["last_command"]["datastream"], "dose_ab");
  ASSERT_TRUE(rig.cloud.wait("batch_ds"));
  EXPECT_EQ(rig.doses, 0);
}

// Issue 20, item 5: a retained dose ran at publish and again after every
// broker restart. A retained write is delivered flagged as retained only on
// a (re)subscribe; it runs at most once.
TEST(TelemetryBlynk, ARetainedDoseRunsAtMostOnce) {
  BlynkRig rig(0);  // no sync window: the retained guard alone
  rig.start();
  auto before = rig.handled();
  rig.cloud.publish("downlink/ds/dose_ab", "400", 1, /*retain=*/true);
  EXPECT_EQ(rig.next_reply(before)["ok"], true);
  EXPECT_EQ(rig.doses, 1);
  for (const char* restart : {"broker", "hydrod"}) {
    SCOPED_TRACE(restart);
    before = rig.handled();
    if (std::string(restart) == "broker") {
      rig.broker.stop();
      rig.broker.start();
    } else {
      rig.stop();
      before = 0;
      rig.start();
    }
    const json r = rig.next_reply(before);
    EXPECT_EQ(r["error"]["code"], "refused") << r;
    EXPECT_NE(r["error"]["message"].get<std::string>().find("retained command not executed"),
              std::string::npos)
        << r;
    EXPECT_EQ(rig.doses, 1);
  }
  // A live write still runs.
  before = rig.handled();
  rig.cloud.publish("downlink/ds/dose_ab", "300");
  EXPECT_EQ(rig.next_reply(before)["ok"], true);
  EXPECT_EQ(rig.doses, 2);
}

// Issue 20, item 5: Blynk's state sync sends a datastream's stored value
// right after the device connects, as a plain write: within
// blynk.sync_window_s of subscribing it is not run.
TEST(TelemetryBlynk, AWriteReplayedAtConnectIsNotRun) {
  BlynkRig rig(2);
  rig.start();
  // What the server does at connect: the stored value, at once.
  auto before = rig.handled();
  rig.cloud.publish("downlink/ds/dose_ab", "400");
  json r = rig.next_reply(before);
  EXPECT_EQ(r["error"]["code"], "refused") << r;
  EXPECT_NE(r["error"]["message"].get<std::string>().find("within blynk.sync_window_s (2 s)"),
            std::string::npos)
      << r;
  EXPECT_EQ(rig.doses, 0);
  std::this_thread::sleep_for(2100ms);
  before = rig.handled();
  rig.cloud.publish("downlink/ds/dose_ab", "400");
  EXPECT_EQ(rig.next_reply(before)["ok"], true);
  EXPECT_EQ(rig.doses, 1);
  // Every (re)connect opens the window again.
  rig.stop();
  rig.start();
  rig.cloud.publish("downlink/ds/dose_ab", "400");
  EXPECT_EQ(rig.next_reply(0)["error"]["code"], "refused");
  EXPECT_EQ(rig.doses, 1);
}

TEST(TelemetryBlynk, WrongTokenIsAClearError) {
  TempDir dir;
  Certs certs(dir.path);
  Broker broker({true, &certs, {{"device", kToken}}});
  const auto cfg = parse_config(
      {{"blynk", {{"enabled", true}, {"url", broker.url()}, {"auth_token", "not-the-token"},
                  {"tls", {{"ca_file", certs.ca.string()}}}}}});
  IoThread io;
  auto tel = io.run([&] {
    auto t = std::make_unique<Telemetry>(io.io, cfg, dir.path / "state", nullptr);
    t->start();
    return t;
  });
  json h;
  ASSERT_TRUE(eventually([&] {
    h = io.run([&] { return tel->health()["blynk"]; });
    return h["last_error"].is_string();
  }));
  EXPECT_NE(h["last_error"].get<std::string>().find("check user name and password"), std::string::npos) << h;
  EXPECT_EQ(h.dump().find("not-the-token"), std::string::npos);
  io.run([&] { tel.reset(); });
}

}  // namespace
}  // namespace hydro::telemetry::test
