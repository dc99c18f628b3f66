// Two reservoirs, two hydrods on one broker, as hydrod@east and hydrod@west
// run them (`hydrod --instance NAME`, configs without mqtt.device_id): each
// keeps its own MQTT session (client id hydroctl-NAME) and its own topics, so
// neither takes the other's connection. Real hydrods, a real mosquitto.
#include "hydrod_process.hpp"
#include "support.hpp"

#include <gtest/gtest.h>

namespace hydro::telemetry::test {
namespace {

using nlohmann::json;

std::unique_ptr<apptest::HydrodProcess> start_instance(const std::string& name, const Broker& broker,
                                                       const TempDir& root) {
  const std::string dir = (root.path / name).string();
  fs::create_directories(dir);
  // The instance's paths go to the test directory; the device id is left to
  // --instance, as in a config copied from hydroctl.json.
  return std::make_unique<apptest::HydrodProcess>(
      dir, json{{"mqtt", {{"enabled", true}, {"url", broker.url()}}}},
      std::vector<std::string>{"--instance", name, "--state-dir", dir + "/state", "--socket",
                               dir + "/hydrod.sock"});
}

TEST(TwoInstancesOnOneBroker, EachKeepsItsOwnSessionAndTopics) {
  Broker broker;
  TempDir root;
  Client watcher(broker.url());
  watcher.subscribe("hydroctl/+/availability");
  watcher.subscribe("hydroctl/+/event");
  auto east = start_instance("east", broker, root);
  auto west = start_instance("west", broker, root);

  for (const std::string name : {"east", "west"}) {
    SCOPED_TRACE(name);
    const auto online = watcher.wait("hydroctl/" + name + "/availability", 20s);
    ASSERT_TRUE(online) << broker.log();
    EXPECT_EQ((*online)->to_string(), "online");
    // No Mega here: each reports its own link going down, on its own topic.
    ASSERT_TRUE(watcher.wait("hydroctl/" + name + "/event", 20s)) << broker.log();
  }
  // Side by side for a while: had they one client id, the broker would close
  // one session for the other, and the last will would say "offline".
  EXPECT_FALSE(watcher.wait("hydroctl/east/availability", 3s));
  EXPECT_FALSE(watcher.wait("hydroctl/west/availability", 1s));
  const std::string log = broker.log();
  EXPECT_NE(log.find("as hydroctl-east"), std::string::npos) << log;
  EXPECT_NE(log.find("as hydroctl-west"), std::string::npos) << log;
  EXPECT_EQ(log.find("already connected"), std::string::npos) << log;
  EXPECT_EQ(log.find("hydroctl-rack1"), std::string::npos) << log;
  EXPECT_TRUE(east->running() && west->running());
  EXPECT_EQ(east->stop(), 0);
  EXPECT_EQ(west->stop(), 0);
}

}  // namespace
}  // namespace hydro::telemetry::test
