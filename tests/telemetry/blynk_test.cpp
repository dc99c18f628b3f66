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
  const auto cfg = parse_config(
      {{"blynk",
        {{"enabled", true}, {"url", first.url()}, {"auth_token", kToken},
         {"template_id", "TMPL123"}, {"interval_s", 1}, {"reconnect_min_s", 1},
         {"reconnect_max_s", 2}, {"tls", {{"ca_file", certs.ca.string()}}},
         {"datastreams", {{"ph", "/ph"}, {"tds", "/tds_ppm"}, {"paused", "/paused"}}},
         {"controls", {{"pause", {{"command", "pause"}}},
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
