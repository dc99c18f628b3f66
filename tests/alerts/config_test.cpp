// The `alerts` section: channels of each type, defaults, secrets from files
// only, URL checks, and errors that name the JSON path.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "hydro/config/alerts.hpp"
#include "hydro/config/hydrod.hpp"

namespace hydro::alerts {
namespace {

struct Parsed {
  AlertsConfig cfg;
  config::Issues issues;
};

Parsed parse(const std::string& text) {
  Parsed p;
  const auto j = nlohmann::json::parse(text);
  p.cfg = parse_alerts_config(config::ObjectReader(&j, "alerts", p.issues), p.issues);
  return p;
}

class SecretFile {
 public:
  SecretFile(const std::string& content, mode_t mode) {
    char tmpl[] = "/tmp/hydro-alerts-secret-XXXXXX";
    const int fd = ::mkstemp(tmpl);
    path_ = tmpl;
    ::close(fd);
    std::ofstream(path_) << content;
    ::chmod(path_.c_str(), mode);
  }
  ~SecretFile() { std::filesystem::remove(path_); }
  [[nodiscard]] const std::string& path() const { return path_; }

 private:
  std::string path_;
};

TEST(AlertsConfig, AbsentSectionSendsNothing) {
  config::Issues issues;
  const auto cfg = parse_alerts_config(config::ObjectReader(nullptr, "alerts", issues), issues);
  EXPECT_TRUE(issues.ok());
  EXPECT_FALSE(cfg.enabled());
  EXPECT_EQ(cfg, AlertsConfig{});
}

TEST(AlertsConfig, EveryChannelTypeAndTheKeysBeside) {
  SecretFile token("tok-123\n", 0600), password("pw-456", 0600);
  const auto p = parse(R"({"channels": [
      {"type": "ntfy", "url": "https://ntfy.sh", "topic": "rack1-alerts", "token_file": ")" +
                       token.path() + R"(", "min_severity": "warning"},
      {"type": "webhook", "url": "http://127.0.0.1:8123/api/webhook/x"},
      {"type": "webhook", "url": "http://example.org/hook", "name": "nodered"},
      {"type": "email", "smtp_url": "smtp://mail.example.org:587", "from": "hydro@example.org",
       "to": ["a@example.org", "b@example.org"], "user": "hydro", "password_file": ")" +
                       password.path() + R"("}],
    "send_clears": false, "repeat_h": 6, "max_age_h": 24, "throttle_per_hour": 5,
    "throttle_window_s": 600,
    "quiet_hours": {"start": "22:30", "end": "07:00"}})");
  ASSERT_TRUE(p.issues.ok()) << p.issues.str();
  ASSERT_EQ(p.cfg.channels.size(), 4u);
  const auto& n = p.cfg.channels[0];
  EXPECT_EQ(n.type, ChannelType::ntfy);
  EXPECT_EQ(n.name, "ntfy");
  EXPECT_EQ(n.topic, "rack1-alerts");
  EXPECT_EQ(n.token, "tok-123");
  EXPECT_EQ(n.min_severity, Severity::warning);
  EXPECT_EQ(p.cfg.channels[1].name, "webhook");
  EXPECT_EQ(p.cfg.channels[1].min_severity, Severity::info);
  EXPECT_EQ(p.cfg.channels[2].name, "nodered");
  const auto& e = p.cfg.channels[3];
  EXPECT_EQ(e.type, ChannelType::email);
  EXPECT_EQ(e.to, (std::vector<std::string>{"a@example.org", "b@example.org"}));
  EXPECT_EQ(e.password, "pw-456");
  EXPECT_FALSE(p.cfg.send_clears);
  EXPECT_EQ(p.cfg.repeat_h, 6);
  EXPECT_EQ(p.cfg.max_age_h, 24);
  EXPECT_EQ(p.cfg.throttle_per_hour, 5);
  EXPECT_EQ(p.cfg.throttle_window_s, 600);
  ASSERT_TRUE(p.cfg.quiet_hours);
  EXPECT_EQ(p.cfg.quiet_hours->start_min, 22 * 60 + 30);
  EXPECT_EQ(p.cfg.quiet_hours->end_min, 7 * 60);
}

TEST(AlertsConfig, DefaultNamesAreUnique) {
  const auto p = parse(R"({"channels": [{"type": "webhook", "url": "http://a.example/x"},
                                        {"type": "webhook", "url": "http://b.example/x"}]})");
  ASSERT_TRUE(p.issues.ok()) << p.issues.str();
  EXPECT_EQ(p.cfg.channels[1].name, "webhook_2");
  EXPECT_EQ(p.cfg.repeat_h, 12);
  EXPECT_EQ(p.cfg.throttle_per_hour, 10);
  EXPECT_EQ(p.cfg.throttle_window_s, 3600);
  EXPECT_TRUE(p.cfg.send_clears);
}

// A Blynk channel has no keys of its own: it publishes through the `blynk`
// section's link, which must be enabled.
TEST(AlertsConfig, BlynkChannelNeedsTheBlynkLink) {
  config::Issues issues;
  EXPECT_FALSE(app::parse_config(nlohmann::json::parse(R"({"serial": {"port": "/dev/ttyACM0"}, "alerts": {"channels": [
      {"type": "webhook", "url": "http://x.example"}, {"type": "blynk"}]}})"),
                                 issues));
  ASSERT_FALSE(issues.ok());
  EXPECT_EQ(issues.errors().front().path, "alerts.channels[1].type") << issues.str();
  EXPECT_NE(issues.errors().front().message.find("blynk.enabled"), std::string::npos);
  config::Issues fine;
  const auto cfg = app::parse_config(nlohmann::json::parse(R"({
      "serial": {"port": "/dev/ttyACM0"},
      "blynk": {"enabled": true, "auth_token": "t0k", "template_id": "TMPL1"},
      "alerts": {"channels": [{"type": "blynk", "min_severity": "critical"}]}})"),
                                     fine);
  ASSERT_TRUE(cfg) << fine.str();
  ASSERT_EQ(cfg->alerts.channels.size(), 1u);
  EXPECT_EQ(cfg->alerts.channels[0].type, ChannelType::blynk);
  EXPECT_EQ(cfg->alerts.channels[0].name, "blynk");
  EXPECT_EQ(cfg->alerts.channels[0].min_severity, Severity::critical);
}

TEST(AlertsConfig, DigestAtALocalTime) {
  const auto p = parse(R"({"digest": {"at": "07:30"}})");
  ASSERT_TRUE(p.issues.ok()) << p.issues.str();
  ASSERT_TRUE(p.cfg.digest);
  EXPECT_EQ(p.cfg.digest->at_min, 7 * 60 + 30);
  EXPECT_FALSE(parse("{}").cfg.digest);
}

TEST(AlertsConfig, ErrorsNameTheJsonPath) {
  SecretFile open_to_all("tok", 0644);
  struct Case {
    std::string json;
    std::string path;  // of the first error
    std::string says;  // part of its message
  } cases[] = {
      {R"({"channels": [{"type": "ntfy", "url": "ftp://x.example", "topic": "t"}]})",
       "alerts.channels[0].url", "http:// or https://"},
      {R"({"channels": [{"type": "webhook", "url": "file:///etc/passwd"}]})",
       "alerts.channels[0].url", "http:// or https://"},
      {R"({"channels": [{"type": "webhook", "url": "https://user:pw@x.example/h"}]})",
       "alerts.channels[0].url", "credentials"},
      {R"({"channels": [{"type": "webhook", "url": "http:///nohost"}]})", "alerts.channels[0].url",
       "host"},
      {R"({"channels": [{"type": "webhook", "url": "http://x.example/a b"}]})",
       "alerts.channels[0].url", "spaces"},
      {R"({"channels": [{"type": "webhook"}]})", "alerts.channels[0].url", ""},
      {R"({"channels": [{"type": "email", "smtp_url": "https://mail.example", "from": "a@b.c",
          "to": ["d@e.f"]}]})",
       "alerts.channels[0].smtp_url", "smtp:// or smtps://"},
      {R"({"channels": [{"type": "email", "smtp_url": "smtps://mail.example", "from": "a@b.c",
          "to": ["d@e.f", "evil@x.org\r\nBcc: z@y.org"]}]})",
       "alerts.channels[0].to[1]", "e-mail address"},
      {R"({"channels": [{"type": "email", "smtp_url": "smtps://mail.example", "from": "a@b.c",
          "to": []}]})",
       "alerts.channels[0].to", "at least one"},
      {R"({"channels": [{"type": "ntfy", "url": "https://ntfy.sh", "topic": "a/b"}]})",
       "alerts.channels[0].topic", "ntfy topic"},
      {R"({"channels": [{"type": "pager"}]})", "alerts.channels[0].type", ""},
      {R"({"channels": [{"type": "webhook", "url": "http://x.example", "topic": "t"}]})",
       "alerts.channels[0].topic", ""},
      // Secrets from files only.
      {R"({"channels": [{"type": "webhook", "url": "http://x.example", "token": "abc"}]})",
       "alerts.channels[0].token", ""},
      {R"({"channels": [{"type": "webhook", "url": "http://x.example", "token_file": ")" +
           open_to_all.path() + R"("}]})",
       "alerts.channels[0].token_file", "readable by every user"},
      {R"({"channels": [{"type": "webhook", "url": "http://x.example", "min_severity": "high"}]})",
       "alerts.channels[0].min_severity", ""},
      {R"({"channels": [{"type": "webhook", "url": "http://x.example", "name": "a"},
                        {"type": "webhook", "url": "http://y.example", "name": "a"}]})",
       "alerts.channels[1].name", "names two channels"},
      {R"({"channels": [{"type": "blynk", "url": "http://x.example"}]})",
       "alerts.channels[0].url", "unknown key"},
      {R"({"channels": [42]})", "alerts.channels[0]", "object"},
      {R"({"quiet_hours": {"start": "25:00", "end": "07:00"}})", "alerts.quiet_hours.start",
       "HH:MM"},
      {R"({"quiet_hours": {"start": "07:00", "end": "07:00"}})", "alerts.quiet_hours.end",
       "differ"},
      {R"({"throttle_per_hour": 0})", "alerts.throttle_per_hour", ""},
      {R"({"throttle_window_s": 0})", "alerts.throttle_window_s", ""},
      {R"({"throttle_window_s": 2.5})", "alerts.throttle_window_s", ""},
      {R"({"digest": true})", "alerts.digest", ""},
      {R"({"digest": {}})", "alerts.digest.at", ""},
      {R"({"digest": {"at": "8am"}})", "alerts.digest.at", "HH:MM"},
      {R"({"digest": {"at": "08:00", "to": "x"}})", "alerts.digest.to", "unknown key"},
  };
  for (const auto& c : cases) {
    const auto p = parse(c.json);
    ASSERT_FALSE(p.issues.ok()) << c.json;
    const auto& first = p.issues.errors().front();
    EXPECT_EQ(first.path, c.path) << c.json << "\n" << p.issues.str();
    EXPECT_NE(first.message.find(c.says), std::string::npos) << first.message;
  }
}

TEST(AlertsConfig, SecretsNeverInAnError) {
  SecretFile readable("s3cret-token-value", 0644);
  const auto p = parse(R"({"channels": [{"type": "webhook", "url": "http://x.example",
                          "token_file": ")" +
                       readable.path() + R"("}]})");
  ASSERT_FALSE(p.issues.ok());
  EXPECT_EQ(p.issues.str().find("s3cret"), std::string::npos) << p.issues.str();
}

}  // namespace
}  // namespace hydro::alerts
