// The delivery edge against real receivers on loopback: Python's
// http.server (tests/alerts/http_receiver.py) for ntfy and the webhook,
// aiosmtpd (tests/alerts/smtp_receiver.py) for e-mail. The service is
// driven directly, on the real clock, with a short backoff.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <future>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "hydro/alerts/delivery.hpp"
#include "receivers.hpp"

namespace hydro::alerts {
namespace {

using namespace hydro::alerts::test;
namespace fs = std::filesystem;
using namespace std::chrono_literals;

Notification alert(std::size_t channel, std::int64_t id, const std::string& code,
                   Severity sev = Severity::critical) {
  Notification n;
  n.channel = channel;
  n.key = "a" + std::to_string(id) + ".raised";
  n.alarm_id = id;
  n.code = code;
  n.severity = sev;
  n.title = "rack1: " + code + " (" + to_string(sev) + ")";
  n.message = "pH sensor: no reading \"quoted\" \x01 ü";
  n.created_ms = now_ms();
  return n;
}

ChannelConfig webhook(const std::string& url, std::string token = "") {
  ChannelConfig c;
  c.type = ChannelType::webhook;
  c.name = "webhook";
  c.url = url;
  c.token = std::move(token);
  return c;
}

Delivery::Options fast() {
  Delivery::Options o;
  o.timeout_s = 2;
  o.backoff_min_ms = 100;
  o.backoff_max_ms = 400;
  return o;
}

// Log lines hydrod's logger writes while a test runs.
class LogCapture {
 public:
  LogCapture() {
    auto sink = std::make_shared<spdlog::sinks::ostream_sink_mt>(out_);
    old_ = spdlog::default_logger();
    spdlog::set_default_logger(std::make_shared<spdlog::logger>("capture", sink));
    spdlog::set_level(spdlog::level::trace);
  }
  ~LogCapture() { spdlog::set_default_logger(old_); }
  [[nodiscard]] std::string text() const { return out_.str(); }

 private:
  std::ostringstream out_;
  std::shared_ptr<spdlog::logger> old_;
};

TEST(AlertDelivery, WebhookAndNtfyCarryCodeSeverityAndReservoir) {
  Dir dir;
  HttpReceiver rx(dir);
  AlertsConfig cfg;
  cfg.channels.push_back(webhook(rx.url("/hook")));
  ChannelConfig ntfy;
  ntfy.type = ChannelType::ntfy;
  ntfy.name = "phone";
  ntfy.url = rx.url();
  ntfy.topic = "rack1-alerts";
  ntfy.token = "tk_ntfy_9f3a";
  cfg.channels.push_back(ntfy);
  const auto t0 = std::chrono::steady_clock::now();
  Delivery d(cfg, "rack1", (dir / "outbox.sqlite").string(), fast());
  d.submit({alert(0, 7, "sensor_ph"), alert(1, 7, "sensor_ph")});
  ASSERT_TRUE(eventually([&] { return rx.requests().size() == 2; }));
  // The goal: raised to the receiver's 200 in <= 2 s on loopback.
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 2s);
  for (const auto& r : rx.requests()) {
    if (r["path"] == "/hook") {
      EXPECT_EQ(r["headers"]["Content-Type"], "application/json");
      const auto body = nlohmann::json::parse(r["body"].get<std::string>());
      EXPECT_EQ(body["code"], "sensor_ph");
      EXPECT_EQ(body["severity"], "critical");
      EXPECT_EQ(body["reservoir"], "rack1");
      EXPECT_EQ(body["alarm_id"], 7);
      EXPECT_EQ(body["id"], "a7.raised");
      EXPECT_EQ(body["kind"], "raised");
      // The control byte and the quotes arrive as JSON escapes, intact.
      EXPECT_EQ(body["message"], "pH sensor: no reading \"quoted\" \x01 ü");
      EXPECT_FALSE(r["headers"].contains("Authorization"));
    } else {
      EXPECT_EQ(r["path"], "/rack1-alerts");
      EXPECT_EQ(r["headers"]["Title"], "rack1: sensor_ph (critical)");
      EXPECT_EQ(r["headers"]["Priority"], "5");
      EXPECT_EQ(r["headers"]["Tags"], "critical,sensor_ph");
      EXPECT_EQ(r["headers"]["Authorization"], "Bearer tk_ntfy_9f3a");
    }
  }
  ASSERT_TRUE(eventually([&] { return d.status()[1].sent == 1; }));
  const auto s = d.status();
  EXPECT_GT(s[0].last_success_ms, 0);
  EXPECT_EQ(s[0].queued, 0);
  EXPECT_EQ(s[1].queued, 0);
}

TEST(AlertDelivery, OutageAndRestartGiveExactlyOnce) {
  Dir dir;
  HttpReceiver rx(dir);
  const int port = rx.port();
  rx.stop();  // down: connection refused
  AlertsConfig cfg;
  cfg.channels.push_back(webhook("http://127.0.0.1:" + std::to_string(port) + "/hook"));
  const auto a = alert(0, 11, "fill_timeout");
  {
    Delivery d(cfg, "rack1", (dir / "outbox.sqlite").string(), fast());
    d.submit({a});
    ASSERT_TRUE(eventually([&] { return !d.status()[0].last_error.empty(); }));
    EXPECT_EQ(d.status()[0].queued, 1);
  }  // hydrod stops with the alert queued
  Delivery d(cfg, "rack1", (dir / "outbox.sqlite").string(), fast());
  EXPECT_EQ(d.status()[0].queued, 1);
  d.submit({a});  // the restart offers the open alarm's raise again
  d.flush();
  EXPECT_EQ(d.status()[0].queued, 1);
  // Back, answering 500 first, then 200.
  rx.mode("500");
  rx.start(port);
  ASSERT_TRUE(eventually([&] { return rx.answered(500) >= 1; }));
  rx.mode("200");
  ASSERT_TRUE(eventually([&] { return rx.answered(200) == 1; }));
  std::this_thread::sleep_for(1s);  // several backoffs: nothing more arrives
  EXPECT_EQ(rx.answered(200), 1u);
  EXPECT_EQ(d.status()[0].queued, 0);
  const auto rows = d.listing().recent;
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].state, "sent");
  EXPECT_GE(rows[0].attempts, 3);
}

// alerts_test: every channel at once, each with what its receiver really
// answered, within the test's timeout even with one that hangs; nothing is
// queued and no channel's status changes.
TEST(AlertDelivery, TestReportsEachChannelsRealOutcomeAtOnce) {
  Dir d_ok, d_401, d_hang, d_gone;
  HttpReceiver ok(d_ok), unauthorized(d_401), hang(d_hang), gone(d_gone);
  unauthorized.mode("401");
  hang.mode("hang");
  const int down_port = gone.port();
  gone.stop();
  AlertsConfig cfg;
  for (const auto& [name, url] :
       {std::pair{"ok", ok.url("/hook")}, {"bad", unauthorized.url("/hook")},
        {"down", "http://127.0.0.1:" + std::to_string(down_port) + "/hook"},
        {"hang", hang.url("/hook")}}) {
    cfg.channels.push_back(webhook(url));
    cfg.channels.back().name = name;
  }
  auto opt = fast();
  opt.test_timeout_s = 1;
  Delivery d(cfg, "rack1", (d_ok / "outbox.sqlite").string(), opt);
  std::promise<std::vector<TestResult>> p;
  const auto start = std::chrono::steady_clock::now();
  d.test(cfg.channels, [&](std::vector<TestResult> rs) { p.set_value(std::move(rs)); });
  auto f = p.get_future();
  ASSERT_EQ(f.wait_for(5s), std::future_status::ready);
  // At once: about one timeout (1 s), not four. A figure, not a check.
  std::printf("alerts test of 4 channels answered in %.0f ms\n",
              std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
                  .count());
  const auto rs = f.get();
  ASSERT_EQ(rs.size(), 4u);
  EXPECT_EQ(rs[0].channel, "ok");
  EXPECT_EQ(rs[0].result.outcome, SendResult::Outcome::accepted);
  EXPECT_EQ(rs[0].result.detail, "HTTP 200");
  EXPECT_EQ(rs[1].result.outcome, SendResult::Outcome::rejected);
  EXPECT_EQ(rs[1].result.detail, "HTTP 401");
  EXPECT_EQ(rs[2].result.outcome, SendResult::Outcome::retry);
  EXPECT_NE(rs[2].result.detail.find("onnect"), std::string::npos) << rs[2].result.detail;
  EXPECT_EQ(rs[3].result.outcome, SendResult::Outcome::retry);
  EXPECT_NE(rs[3].result.detail.find("imeout"), std::string::npos) << rs[3].result.detail;
  const auto body = nlohmann::json::parse(ok.requests().at(0)["body"].get<std::string>());
  EXPECT_EQ(body["kind"], "test");
  EXPECT_EQ(body["reservoir"], "rack1");
  for (const auto& s : d.status()) {
    EXPECT_FALSE(s.rejected) << s.name;
    EXPECT_EQ(s.queued, 0) << s.name;
  }
  EXPECT_TRUE(d.listing().recent.empty());
}

// Blynk's event/<code>: the alarm's code for a raise, fixed codes for the
// rest; the description one line, cut to Blynk's 300 characters without
// splitting a character.
TEST(AlertDelivery, BlynkEventsCarryTheCodeAndAShortDescription) {
  auto n = alert(0, 7, "no_effect_ph_down");
  EXPECT_EQ(blynk_event(n).code, "no_effect_ph_down");
  EXPECT_EQ(blynk_event(n).description.find('\n'), std::string::npos);
  EXPECT_NE(blynk_event(n).description.find("rack1: no_effect_ph_down (critical): "),
            std::string::npos);
  n.kind = Notification::Kind::cleared;
  EXPECT_EQ(blynk_event(n).code, "alarm_cleared");
  n.kind = Notification::Kind::summary;
  EXPECT_EQ(blynk_event(n).code, "alert_summary");
  n.kind = Notification::Kind::test;
  EXPECT_EQ(blynk_event(n).code, "alert_test");
  n.message = std::string(297 - n.title.size(), 'x') + "\u00fc\u00fc\n2";  // a 2-byte char at 299..300
  const auto d = blynk_event(n).description;
  EXPECT_LE(d.size(), kBlynkDescriptionMax);
  EXPECT_EQ(d.size(), 299u);
  EXPECT_NO_THROW((void)nlohmann::json(d).dump());  // valid UTF-8
}

TEST(AlertDelivery, HangingReceiverTimesOutThenDelivers) {
  Dir dir;
  HttpReceiver rx(dir);
  rx.mode("hang");
  AlertsConfig cfg;
  cfg.channels.push_back(webhook(rx.url("/hook")));
  auto opt = fast();
  opt.timeout_s = 1;
  Delivery d(cfg, "rack1", (dir / "outbox.sqlite").string(), opt);
  d.submit({alert(0, 3, "link_down")});
  ASSERT_TRUE(eventually([&] { return !d.status()[0].last_error.empty(); }, 5s));
  EXPECT_NE(d.status()[0].last_error.find("imeout"), std::string::npos) << d.status()[0].last_error;
  rx.mode("200");
  ASSERT_TRUE(eventually([&] { return rx.answered(200) == 1; }));
}

TEST(AlertDelivery, UnauthorizedRejectsTheChannelAndStopsRetrying) {
  Dir dir;
  HttpReceiver rx(dir);
  rx.mode("401");
  AlertsConfig cfg;
  cfg.channels.push_back(webhook(rx.url("/hook"), "tk_wrong_c0ffee"));
  std::mutex mu;
  std::vector<std::string> rejected;
  Delivery d(cfg, "rack1", (dir / "outbox.sqlite").string(), fast(),
             [&](const std::string& ch, const std::string& why) {
               std::lock_guard l(mu);
               rejected.push_back(ch + ": " + why);
             });
  d.submit({alert(0, 1, "sensor_ph"), alert(0, 2, "sensor_tds")});
  ASSERT_TRUE(eventually([&] { return d.status()[0].rejected; }));
  std::this_thread::sleep_for(1s);  // 10 of the retry backoffs
  EXPECT_EQ(rx.requests().size(), 1u);
  EXPECT_EQ(d.status()[0].last_error, "HTTP 401");
  EXPECT_EQ(d.status()[0].queued, 2);  // kept for a restart with a mended config
  std::lock_guard l(mu);
  EXPECT_EQ(rejected, (std::vector<std::string>{"webhook: HTTP 401"}));
}

// A reload mends a rejected channel: its queued alerts go out under the new
// settings, none lost; a channel kept as it was keeps its rows and counts.
TEST(AlertDelivery, ReconfigureMendsARejectedChannelWithoutLosingItsQueue) {
  Dir d_bad, d_good, d_other;
  HttpReceiver bad(d_bad), good(d_good), other(d_other);
  bad.mode("401");
  other.mode("500");
  AlertsConfig cfg;
  cfg.channels.push_back(webhook(bad.url("/hook")));
  cfg.channels.push_back(webhook(other.url("/hook")));
  cfg.channels[1].name = "other";
  Delivery d(cfg, "rack1", (d_bad / "outbox.sqlite").string(), fast());
  d.submit({alert(0, 1, "sensor_ph"), alert(0, 2, "sensor_tds"), alert(1, 3, "link_down")});
  ASSERT_TRUE(eventually([&] { return d.status()[0].rejected && other.answered(500) >= 1; }));
  EXPECT_EQ(d.status()[0].queued, 2);
  auto mended = cfg;
  mended.channels[0].url = good.url("/hook");
  d.reconfigure(mended);
  ASSERT_TRUE(eventually([&] { return good.answered(200) == 2; })) << d.status()[0].last_error;
  ASSERT_TRUE(eventually([&] { return d.status()[0].queued == 0; }));
  EXPECT_FALSE(d.status()[0].rejected);
  EXPECT_EQ(d.status()[0].sent, 2);
  EXPECT_EQ(bad.requests().size(), 1u);  // the rejected one was not tried again
  EXPECT_EQ(d.status()[1].queued, 1);     // "other", unchanged, still retrying
  EXPECT_EQ(d.status()[1].last_error, "HTTP 500");
  // Alerts submitted after the reload go by the new config's channels.
  d.submit({alert(0, 4, "level_high")});
  ASSERT_TRUE(eventually([&] { return good.answered(200) == 3; }));
}

TEST(AlertDelivery, FloodGivesTheThrottleCountAndOneSummary) {
  Dir dir;
  HttpReceiver rx(dir);
  AlertsConfig cfg;
  cfg.channels.push_back(webhook(rx.url("/hook")));
  cfg.throttle_per_hour = 10;
  Rules rules(cfg, "rack1");
  Delivery d(cfg, "rack1", (dir / "outbox.sqlite").string(), fast());
  const auto t0 = now_ms();
  for (int i = 1; i <= 500; ++i) {  // 1,000 raises and clears
    const Time t{t0 + i, 12 * 60};
    d.submit(rules.on_event({AlarmEvent::Kind::raised, i, "sensor_tds", "flapping"}, t));
    d.submit(rules.on_event({AlarmEvent::Kind::cleared, i, "sensor_tds", ""}, t));
  }
  d.submit(rules.tick({t0 + 1 + 3'600'000, 12 * 60}));
  ASSERT_TRUE(eventually([&] { return rx.requests().size() >= 11; }))
      << rx.requests().size() << " " << d.status()[0].queued << " " << d.status()[0].last_error;
  std::this_thread::sleep_for(300ms);
  const auto reqs = rx.requests();
  ASSERT_EQ(reqs.size(), 11u);
  const auto summary = nlohmann::json::parse(reqs.back()["body"].get<std::string>());
  EXPECT_EQ(summary["kind"], "summary");
  EXPECT_NE(summary["title"].get<std::string>().find("990 more alerts"), std::string::npos);
}

TEST(AlertDelivery, OldAlertsAreDroppedWithAReason) {
  Dir dir;
  LogCapture log;
  AlertsConfig cfg;
  cfg.channels.push_back(webhook("http://127.0.0.1:9/hook"));  // discard port: refused
  cfg.max_age_h = 0.1;
  Delivery d(cfg, "rack1", (dir / "outbox.sqlite").string(), fast());
  auto old = alert(0, 5, "level_high");
  old.created_ms -= 7 * 60'000;  // 7 min > 6 min
  d.submit({old});
  ASSERT_TRUE(eventually([&] { return d.status()[0].dropped == 1; }));
  EXPECT_EQ(d.status()[0].queued, 0);
  // The listing follows right after the row is written.
  ASSERT_TRUE(eventually([&] {
    const auto l = d.listing().recent;
    return l.size() == 1 && l[0].state == "dropped";
  }));
  const auto rows = d.listing().recent;
  EXPECT_NE(rows[0].last_error.find("max_age_h"), std::string::npos);
  EXPECT_NE(log.text().find("a5.raised to webhook dropped"), std::string::npos) << log.text();
}

TEST(AlertDelivery, SmtpMessageIsWellFormedAndAuthenticated) {
  Dir dir;
  const std::string password = "pw_smtp_7d41e";
  fs::remove(dir / "smtp.port");
  Process smtp({HYDRO_PYTHON3, HYDRO_ALERTS_TESTS "/smtp_receiver.py", (dir / "smtp.port").string(),
                (dir / "smtp.log").string(), "hydro:" + password});
  ASSERT_TRUE(eventually([&] { return fs::exists(dir / "smtp.port"); }));
  const auto port = slurp(dir / "smtp.port");
  AlertsConfig cfg;
  ChannelConfig mail;
  mail.type = ChannelType::email;
  mail.name = "email";
  mail.smtp_url = "smtp://127.0.0.1:" + port;
  mail.from = "hydroctl@example.org";
  mail.to = {"grower@example.org", "helper@example.org"};
  mail.user = "hydro";
  mail.password = password;
  cfg.channels.push_back(mail);
  LogCapture log;
  Delivery d(cfg, "rack1", (dir / "outbox.sqlite").string(), fast());
  auto n = alert(0, 4, "no_effect_ph_down");
  n.message = "3 doses of ph_down in a row\n.\nwithout effect";
  d.submit({n});
  ASSERT_TRUE(eventually([&] { return fs::exists(dir / "smtp.log"); }));
  const auto msgs = lines(dir / "smtp.log");
  ASSERT_EQ(msgs.size(), 1u);
  const auto& m = msgs[0];
  EXPECT_EQ(m["auth_user"], "hydro");
  EXPECT_EQ(m["from"], "hydroctl@example.org");
  EXPECT_EQ(m["to"], (nlohmann::json{"grower@example.org", "helper@example.org"}));
  const auto data = m["data"].get<std::string>();
  EXPECT_NE(data.find("From: hydroctl rack1 <hydroctl@example.org>\r\n"), std::string::npos);
  EXPECT_NE(data.find("To: grower@example.org, helper@example.org\r\n"), std::string::npos);
  EXPECT_NE(data.find("Subject: rack1: no_effect_ph_down (critical)\r\n"), std::string::npos);
  EXPECT_NE(data.find("\r\nDate: "), std::string::npos);
  EXPECT_NE(data.find("\r\nMessage-ID: <rack1.email.a4.raised."), std::string::npos);
  // A lone "." line is part of the text, not the end of the message.
  EXPECT_NE(data.find("in a row\r\n.\r\nwithout effect"), std::string::npos) << data;
  ASSERT_TRUE(eventually([&] { return d.status()[0].sent == 1; }));
  EXPECT_EQ(log.text().find(password), std::string::npos);
}

TEST(AlertDelivery, WrongSmtpPasswordRejectsTheChannel) {
  Dir dir;
  Process smtp({HYDRO_PYTHON3, HYDRO_ALERTS_TESTS "/smtp_receiver.py", (dir / "smtp.port").string(),
                (dir / "smtp.log").string(), "hydro:right"});
  ASSERT_TRUE(eventually([&] { return fs::exists(dir / "smtp.port"); }));
  AlertsConfig cfg;
  ChannelConfig mail;
  mail.type = ChannelType::email;
  mail.name = "email";
  mail.smtp_url = "smtp://127.0.0.1:" + slurp(dir / "smtp.port");
  mail.from = "hydroctl@example.org";
  mail.to = {"grower@example.org"};
  mail.user = "hydro";
  mail.password = "pw_wrong_51aa";
  cfg.channels.push_back(mail);
  LogCapture log;
  Delivery d(cfg, "rack1", (dir / "outbox.sqlite").string(), fast());
  d.submit({alert(0, 1, "link_down")});
  ASSERT_TRUE(eventually([&] { return d.status()[0].rejected; })) << d.status()[0].last_error;
  EXPECT_FALSE(fs::exists(dir / "smtp.log"));
  EXPECT_EQ(log.text().find("pw_wrong_51aa"), std::string::npos);
  EXPECT_EQ(d.status()[0].last_error.find("pw_wrong_51aa"), std::string::npos);
}

TEST(AlertDelivery, SecretsInNoLogStatusOrOutboxRow) {
  Dir dir;
  HttpReceiver rx(dir);
  rx.mode("500");
  const std::string token = "tk_secret_b7e2d9";
  AlertsConfig cfg;
  cfg.channels.push_back(webhook(rx.url("/hook"), token));
  LogCapture log;
  {
    Delivery d(cfg, "rack1", (dir / "outbox.sqlite").string(), fast());
    d.submit({alert(0, 1, "sensor_ph")});
    ASSERT_TRUE(eventually([&] { return rx.answered(500) >= 2; }));
    rx.mode("200");
    ASSERT_TRUE(eventually([&] { return d.status()[0].sent == 1; }));
    for (const auto& s : d.status()) EXPECT_EQ(s.last_error.find(token), std::string::npos);
  }
  // It was sent (the receiver saw it), and is nowhere else.
  EXPECT_EQ(rx.requests().back()["headers"]["Authorization"], "Bearer " + token);
  EXPECT_EQ(log.text().find(token), std::string::npos) << log.text();
  for (const auto& f : fs::directory_iterator(dir / "")) {
    if (f.path().filename().string().starts_with("outbox")) {
      EXPECT_EQ(slurp(f.path()).find(token), std::string::npos) << f.path();
    }
  }
}

}  // namespace
}  // namespace hydro::alerts
