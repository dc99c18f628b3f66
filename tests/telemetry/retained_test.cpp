// What hydrod leaves retained on the broker follows its config across
// restarts: a new device id, or Home Assistant discovery turned off, clears
// the retained configs (and the old device's state) a run published before,
// so Home Assistant keeps no dead device. A damaged record of those topics is
// reported and rewritten, and changes nothing else. Real hydrod, real mosquitto.
#include "hydrod_process.hpp"
#include "support.hpp"

#include <gtest/gtest.h>

#include <fstream>

namespace hydro::telemetry::test {
namespace {

using nlohmann::json;

// What a Home Assistant starting now would find on the broker.
std::map<std::string, std::string> on_the_broker(const Broker& broker) {
  Client fresh(broker.url());
  fresh.subscribe("#");
  return fresh.retained(1500ms);
}

std::size_t count_containing(const std::map<std::string, std::string>& m, const std::string& part) {
  std::size_t n = 0;
  for (const auto& [topic, payload] : m)
    if (topic.find(part) != std::string::npos) ++n;
  return n;
}

bool has(const std::map<std::string, std::string>& m, const std::string& topic) {
  return m.contains(topic);
}

std::string describe(const std::map<std::string, std::string>& m) {
  std::string s;
  for (const auto& [topic, payload] : m) s += topic + "\n";
  return s;
}

TEST(RetainedAcrossRestarts, NewDeviceIdOrDiscoveryOffClearsWhatWasPublishedBefore) {
  Broker broker;
  TempDir root;
  const std::string dir = root.path.string();
  auto mqtt = [&](const std::string& device, bool discovery) {
    return json{{"mqtt",
                 {{"enabled", true}, {"url", broker.url()}, {"device_id", device},
                  {"commands_enabled", true}, {"homeassistant", {{"enabled", discovery}}}}}};
  };
  apptest::HydrodProcess hydrod(dir, mqtt("old", true));
  const std::string number_old = "homeassistant/number/hydroctl_old/dose_amount/config";
  std::map<std::string, std::string> seen;
  // The dose amount's config is the last of the discovery burst.
  ASSERT_TRUE(eventually([&] { return has(seen = on_the_broker(broker), number_old); }, 30s))
      << describe(seen) << hydrod.log();
  EXPECT_GE(count_containing(seen, "hydroctl_old/"), 20u) << describe(seen);
  EXPECT_TRUE(has(seen, "hydroctl/old/availability"));
  ASSERT_EQ(hydrod.stop(), 0);

  // Restarted as "new": nothing of "old" stays, "new" has its own.
  json config = hydrod.config();
  config.merge_patch(mqtt("new", true));
  hydrod.write_config(config.dump(2));
  hydrod.start();
  const std::string number_new = "homeassistant/number/hydroctl_new/dose_amount/config";
  ASSERT_TRUE(eventually([&] {
    seen = on_the_broker(broker);
    return has(seen, number_new) && count_containing(seen, "old") == 0;
  }, 30s)) << describe(seen) << hydrod.log();
  EXPECT_GE(count_containing(seen, "hydroctl_new/"), 20u) << describe(seen);
  EXPECT_NE(hydrod.log().find("retained topics an earlier run published and this one does not"),
            std::string::npos) << hydrod.log();
  ASSERT_EQ(hydrod.stop(), 0);

  // Discovery off: no config at all, and not the dose amount; the device's
  // own availability stays.
  config.merge_patch(mqtt("new", false));
  hydrod.write_config(config.dump(2));
  hydrod.start();
  ASSERT_TRUE(eventually([&] {
    seen = on_the_broker(broker);
    return count_containing(seen, "homeassistant/") == 0 && seen["hydroctl/new/availability"] == "online";
  }, 30s)) << describe(seen) << hydrod.log();
  EXPECT_FALSE(has(seen, "hydroctl/new/ha_dose_amount")) << describe(seen);
  ASSERT_EQ(hydrod.stop(), 0);

  // A damaged record: a clear log line, hydrod runs on, the record is rewritten.
  const std::string record = dir + "/state/mqtt-retained.json";
  ASSERT_TRUE(fs::exists(record));
  std::ofstream(record) << "{\"retained_topics\": [\"a/#\"";
  hydrod.start();
  ASSERT_TRUE(eventually([&] {
    return hydrod.log().find("mqtt-retained.json not valid JSON") != std::string::npos;
  }, 30s)) << hydrod.log();
  EXPECT_TRUE(hydrod.running());
  ASSERT_TRUE(eventually([&] {
    try {
      return json::parse(apptest::read_file(record))["retained_topics"].size() == 2;
    } catch (const json::exception&) {
      return false;
    }
  }, 10s)) << apptest::read_file(record);
  EXPECT_EQ(hydrod.stop(), 0);
}

}  // namespace
}  // namespace hydro::telemetry::test
