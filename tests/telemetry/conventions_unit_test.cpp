// Pure parts of the ecosystem conventions: Home Assistant's default_entity_id
// and origin block, the record of retained topics and what a later run clears,
// and Blynk's downlink/diag (parsing, bounding, rate limit).
#include "hydro/telemetry/blynk_diag.hpp"
#include "hydro/telemetry/payloads.hpp"
#include "hydro/telemetry/retained.hpp"
#include "support.hpp"

#include <gtest/gtest.h>

#include <fstream>

namespace hydro::telemetry::test {
namespace {

using nlohmann::json;

MqttConfig mqtt_config(const json& mqtt) { return parse_config({{"mqtt", mqtt}}).mqtt; }

// Every config: default_entity_id is <component>.<object_id> (HA 2025.10+),
// object_id stays for older HA, and the origin block names hydroctl.
TEST(HaDiscovery, DefaultEntityIdAndOriginOnEveryConfig) {
  const auto c = mqtt_config({{"device_id", "t1"}, {"commands_enabled", true}});
  const auto pubs = ha_discovery(c, "9.8.7", "https://example.org/help");
  ASSERT_GT(pubs.size(), 20u);
  for (const auto& p : pubs) {
    SCOPED_TRACE(p.topic);
    // The read-only profile sensor is emptied while the select shows it.
    if (p.topic == "homeassistant/sensor/hydroctl_t1/crop_profile/config") {
      EXPECT_TRUE(p.payload.empty());
      continue;
    }
    ASSERT_FALSE(p.payload.empty());
    const json j = json::parse(p.payload);
    // homeassistant/<component>/hydroctl_t1/<object>/config
    const auto first = p.topic.find('/') + 1;
    const std::string component = p.topic.substr(first, p.topic.find('/', first) - first);
    EXPECT_EQ(j["default_entity_id"], component + "." + j["object_id"].get<std::string>());
    EXPECT_EQ(j["object_id"], j["unique_id"]);
    EXPECT_EQ(j["o"], (json{{"name", "hydroctl"}, {"sw_version", "9.8.7"},
                            {"support_url", "https://example.org/help"}}));
  }
  // No support URL (the default build): no placeholder link in HA.
  for (const auto& p : ha_discovery(c, "9.8.7", "")) {
    if (p.payload.empty()) continue;  // the profile sensor, replaced by the select
    EXPECT_EQ(json::parse(p.payload)["o"], (json{{"name", "hydroctl"}, {"sw_version", "9.8.7"}})) << p.topic;
  }
}

TEST(RetainedTopics, OwnedFollowTheConfig) {
  const auto on = mqtt_config({{"device_id", "a"}});
  const auto configs = ha_discovery(on, "1", "u");
  const auto owned = owned_retained_topics(on, configs);
  EXPECT_TRUE(owned.contains("hydroctl/a/state"));
  EXPECT_TRUE(owned.contains("hydroctl/a/availability"));
  EXPECT_TRUE(owned.contains("hydroctl/a/ha_dose_amount"));
  EXPECT_TRUE(owned.contains("homeassistant/sensor/hydroctl_a/ph/config"));
  // Commands off: their buttons are cleared by ha_discovery, not owned.
  EXPECT_FALSE(owned.contains("homeassistant/switch/hydroctl_a/pause/config"));

  const auto off = mqtt_config({{"device_id", "a"}, {"homeassistant", {{"enabled", false}}}});
  EXPECT_EQ(owned_retained_topics(off, {}),
            (std::set<std::string>{"hydroctl/a/state", "hydroctl/a/availability"}));
}

TEST(RetainedTopics, StaleAreThoseNoLongerPublished) {
  const auto a = mqtt_config({{"device_id", "a"}, {"commands_enabled", true}});
  const auto before = owned_retained_topics(a, ha_discovery(a, "1", "u"));
  // Same config: nothing to clear.
  EXPECT_TRUE(stale_retained_topics(before, before, {}).empty());
  // New device id: every old topic.
  const auto b = mqtt_config({{"device_id", "b"}, {"commands_enabled", true}});
  const auto b_configs = ha_discovery(b, "1", "u");
  const auto to_b = stale_retained_topics(before, owned_retained_topics(b, b_configs), b_configs);
  EXPECT_EQ(std::set<std::string>(to_b.begin(), to_b.end()), before);
  // Commands turned off: the command entities, but ha_discovery empties
  // those itself, so they are not cleared twice.
  const auto quiet = mqtt_config({{"device_id", "a"}});
  const auto q_configs = ha_discovery(quiet, "1", "u");
  EXPECT_TRUE(stale_retained_topics(before, owned_retained_topics(quiet, q_configs), q_configs).empty());
  // Discovery off: every config and the dose amount, not state nor availability.
  const auto off = mqtt_config({{"device_id", "a"}, {"homeassistant", {{"enabled", false}}}});
  const auto to_off = stale_retained_topics(before, owned_retained_topics(off, {}), {});
  EXPECT_EQ(to_off.size(), before.size() - 2);
  for (const auto& t : to_off) EXPECT_TRUE(t.starts_with("homeassistant/") || t == "hydroctl/a/ha_dose_amount") << t;
}

TEST(RetainedRecord, RoundTripsThroughTheFile) {
  TempDir d;
  const auto file = retained_record_path(d.path);
  EXPECT_EQ(load_retained_record(file).topics.size(), 0u);  // first run
  EXPECT_EQ(load_retained_record(file).error, "");
  const std::set<std::string> topics = {"hydroctl/a/state", "homeassistant/sensor/hydroctl_a/ph/config"};
  ASSERT_EQ(save_retained_record(file, topics), "");
  EXPECT_EQ(load_retained_record(file).topics, topics);
  EXPECT_FALSE(fs::exists(file.string() + ".tmp"));
}

struct BadRecord {
  std::string text;
  std::string expected;
};

TEST(RetainedRecord, DamagedRecordsAreRefusedWithAReason) {
  const BadRecord cases[] = {
      {"", "not valid JSON"},
      {"{\"retained_topics\": [", "not valid JSON"},
      {"[]", "expected {\"retained_topics\": [...]}"},
      {"{\"retained_topics\": \"a/b\"}", "expected {\"retained_topics\": [...]}"},
      {"{\"retained_topics\": [1]}", "retained_topics[0] is not a topic name"},
      {"{\"retained_topics\": [\"a/b\", \"a/#\"]}", "retained_topics[1] is not a topic name"},
      {"{\"retained_topics\": [\"a/+/b\"]}", "retained_topics[0] is not a topic name"},
      {"{\"retained_topics\": [\"\"]}", "retained_topics[0] is not a topic name"},
      {json{{"retained_topics", std::vector<std::string>(kMaxRetainedTopics + 1, "x")}}.dump(),
       "holds 1001 topics; at most 1000"},
  };
  for (const auto& c : cases) {
    const auto r = decode_retained_record(c.text);
    EXPECT_TRUE(r.topics.empty()) << c.text;
    EXPECT_NE(r.error.find(c.expected), std::string::npos) << c.text << " -> " << r.error;
  }
  TempDir d;
  const auto file = retained_record_path(d.path);
  std::ofstream(file) << std::string(kMaxRetainedRecordBytes + 1, ' ');
  EXPECT_NE(load_retained_record(file).error.find("at most 262144 are read"), std::string::npos);
}

TEST(BlynkDiag, LevelAndTextFromJsonOrPlainText) {
  using L = BlynkDiag::Level;
  const struct {
    std::string payload;
    L level;
    std::string text;
  } cases[] = {
      {"Too many messages", L::warning, "Too many messages"},
      {R"({"level":"error","msg":"Datastream 'x' not found"})", L::error, "Datastream 'x' not found"},
      {R"({"level":"info","message":"hello"})", L::info, "hello"},
      {R"({"text":"t"})", L::warning, "t"},
      {R"({"level":7,"msg":"odd level"})", L::warning, "odd level"},
      {R"({"other":1})", L::warning, R"({"other":1})"},
      // An empty message (a fuzz finding): the payload is shown, never "".
      {R"({"level":"error","msg":""})", L::error, R"({"level":"error","msg":""})"},
      {"", L::warning, "(empty)"},
      // Control characters cannot forge a log line.
      {"a\nERROR fake line\x1b[31m", L::warning, "a\\x0aERROR fake line\\x1b[31m"},
  };
  for (const auto& c : cases) {
    const auto d = parse_blynk_diag(c.payload);
    EXPECT_EQ(d.level, c.level) << c.payload;
    EXPECT_EQ(d.text, c.text) << c.payload;
  }
  const auto big = parse_blynk_diag(std::string(1 << 20, 'x'));
  EXPECT_EQ(big.text, std::string(kMaxDiagTextChars, 'x') + "...");
}

TEST(BlynkDiag, LimiterLetsABurstThroughPerWindowAndCountsTheRest) {
  DiagLimiter lim(3, 60);
  int logged = 0;
  for (int i = 0; i < 1000; ++i) logged += lim.admit(100 + i * 0.01).log ? 1 : 0;
  EXPECT_EQ(logged, 3);
  EXPECT_EQ(lim.suppressed_total(), 997);
  // The next window: logged again, with the count of those left out.
  const auto v = lim.admit(161);
  EXPECT_TRUE(v.log);
  EXPECT_EQ(v.suppressed_before, 997);
  EXPECT_EQ(lim.admit(162).suppressed_before, 0);
  // A clock that went back starts a new window rather than silencing forever.
  EXPECT_TRUE(lim.admit(10).log);
}

}  // namespace
}  // namespace hydro::telemetry::test
