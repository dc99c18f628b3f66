// A remote command (MQTT, Blynk) through both stages as hydrod runs it: the
// telemetry envelope, then the dispatcher's parse with a remote origin, which
// takes what may come remotely, the fields and the ranges from the one
// command table.
#include <gtest/gtest.h>

#include <map>
#include <ostream>
#include <string>

#include "../param_name.hpp"
#include "hydro/app/requests.hpp"
#include "hydro/telemetry/command.hpp"
#include "hydro/telemetry/payloads.hpp"

namespace hydro::app {
namespace {

struct RemoteCase {
  std::string payload;
  std::string code;     // "" = valid
  std::string message;  // part of the error
};
// ctest lists a case by this, not as a dump of its bytes.
void PrintTo(const RemoteCase& c, std::ostream* os) { *os << c.payload; }

constexpr std::int64_t kNow = 1'714'557'600'000;
const Origin kRemote{true, 60000, 100};

class RemoteCommands : public ::testing::TestWithParam<RemoteCase> {};

TEST_P(RemoteCommands, Table) {
  const auto& c = GetParam();
  const auto v = telemetry::validate_command_text(c.payload);
  ASSERT_TRUE(v.ok()) << v.error_message;
  const auto parsed = parse_request(*v.request, kNow, kRemote);
  if (c.code.empty()) {
    ASSERT_TRUE(parsed.command) << parsed.error_message;
    return;
  }
  ASSERT_FALSE(parsed.command);
  EXPECT_EQ(parsed.error_code, c.code);
  EXPECT_NE(parsed.error_message.find(c.message), std::string::npos) << parsed.error_message;
}

INSTANTIATE_TEST_SUITE_P(
    Table, RemoteCommands,
    ::testing::Values(
        RemoteCase{R"({"id":1,"cmd":"dose","pump":"ph_up","ms":500})", "", ""},
        RemoteCase{R"({"id":"a","cmd":"dose","pump":"ab_mix","ml":2.5})", "", ""},
        RemoteCase{R"({"cmd":"pause"})", "", ""},
        RemoteCase{R"({"cmd":"resume","id":7})", "", ""},
        RemoteCase{R"({"cmd":"ack","alarm_id":3})", "", ""},
        RemoteCase{R"({"cmd":"set_band","ph_min":5.5,"ph_max":6.5})", "", ""},
        RemoteCase{R"({"cmd":"dose","pump":"ph_up","ms":500.0})", "", ""},
        RemoteCase{R"({"cmd":"pause","ts":1765760000.5})", "", ""},
        RemoteCase{R"({"pump":"ph_up"})", "bad_request", "cmd: is required"},
        RemoteCase{R"({"cmd":5})", "bad_request", "cmd: must be a string"},
        RemoteCase{R"({"cmd":"reboot"})", "unknown_command", "unknown command \"reboot\""},
        RemoteCase{R"({"cmd":"calibrate"})", "unknown_command",
                   "for a remote request (expected dose, pause, resume, ack, set_band, profile, alerts_test, bottle)"},
        RemoteCase{R"({"cmd":"bottle","action":"refill","pump":"water"})", "bad_request",
                   "pump: must be one of ph_up, ph_down, ab_mix"},
        RemoteCase{R"({"cmd":"reload"})", "unknown_command", "for a remote request"},
        RemoteCase{R"({"cmd":"tune_reset"})", "unknown_command", "for a remote request"},
        RemoteCase{R"({"cmd":"history"})", "unknown_command", "for a remote request"},
        RemoteCase{R"({"cmd":"dose","pump":"ph_up","ms":"500"})", "bad_request", "ms: must be an integer"},
        RemoteCase{R"({"cmd":"dose","pump":"ph_up","ms":500.5})", "bad_request", "ms: must be an integer"},
        RemoteCase{R"({"cmd":"dose","pump":"ph_up","ms":0})", "bad_request", "ms: must be within [1, 60000]"},
        RemoteCase{R"({"cmd":"dose","pump":"ph_up","ms":60001})", "bad_request", "within [1, 60000]"},
        RemoteCase{R"({"cmd":"dose","pump":"ph_up","ml":100.5})", "bad_request", "ml: must be within [0.001, 100]"},
        RemoteCase{R"({"cmd":"dose","pump":"ph_up","ml":-1})", "bad_request", "ml: must be within"},
        RemoteCase{R"({"cmd":"dose","pump":"water","ms":500})", "bad_request",
                   "pump: must be one of ph_up, ph_down, ab_mix, got \"water\" (water is never pumped remotely)"},
        RemoteCase{R"({"cmd":"dose","pump":"ph_up"})", "bad_request", "exactly one of ms and ml"},
        RemoteCase{R"({"cmd":"dose","pump":"ph_up","ms":5,"ml":1})", "bad_request", "exactly one"},
        RemoteCase{R"({"cmd":"dose","ms":5})", "bad_request", "pump: is required"},
        RemoteCase{R"({"cmd":"pause","force":true})", "bad_request", "force: unknown key"},
        RemoteCase{R"({"cmd":"ack","alarm_id":true})", "bad_request", "alarm_id: must be an integer"},
        RemoteCase{R"({"cmd":"ack"})", "bad_request", "alarm_id: is required"},
        RemoteCase{R"({"cmd":"set_band"})", "bad_request", "at least one"},
        RemoteCase{R"({"cmd":"set_band","ts":1765760000})", "bad_request", "at least one"},
        RemoteCase{R"({"cmd":"set_band","ph_min":7,"ph_max":6})", "bad_request",
                   "ph_min: must be less than ph_max"},
        RemoteCase{R"({"cmd":"set_band","tds_max_ppm":5001})", "bad_request",
                   "tds_max_ppm: must be within [0, 5000]"}),
    [](const auto& i) { return hydro::test::param_name(i.param.payload, i.index); });

TEST(RemoteCommands, TheSocketMayRunWaterAndLongerDoses) {
  const auto parsed = parse_request(
      nlohmann::json{{"cmd", "dose"}, {"pump", "water"}, {"ms", 120000}}, kNow);
  ASSERT_TRUE(parsed.command) << parsed.error_message;
  EXPECT_EQ(std::get<DoseCmd>(*parsed.command).pump, core::Pump::water);
  EXPECT_FALSE(parse_request(nlohmann::json{{"cmd", "dose"}, {"pump", "water"}, {"ms", 120000}},
                             kNow, kRemote)
                   .command);
}

// Home Assistant's bottle entities send commands the table accepts from afar:
// the refill button's payload as it is, the size number's template with
// HA's {{ value }} filled in.
TEST(RemoteCommands, HomeAssistantBottleEntitiesAreBottleCommands) {
  telemetry::MqttConfig mqtt;
  mqtt.commands_enabled = true;
  std::map<std::string, nlohmann::json> entities;
  for (const auto& p : telemetry::ha_discovery(mqtt, "1", "u"))
    if (p.topic.find("/bottle_") != std::string::npos) entities[p.topic] = nlohmann::json::parse(p.payload);
  for (const char* pump : {"ph_up", "ph_down", "ab_mix"}) {
    SCOPED_TRACE(pump);
    auto topic = [&](const char* component, const char* object) {
      return "homeassistant/" + std::string(component) + "/hydroctl_rack1/bottle_" + pump + object + "/config";
    };
    ASSERT_TRUE(entities.count(topic("button", "_refill")));
    ASSERT_TRUE(entities.count(topic("number", "_size_ml")));
    ASSERT_TRUE(entities.count(topic("sensor", "_remaining_ml")));
    ASSERT_TRUE(entities.count(topic("sensor", "_days_left")));
    ASSERT_TRUE(entities.count(topic("sensor", "_use_ml_per_day")));
    const auto refill = parse_request(
        nlohmann::json::parse(entities[topic("button", "_refill")]["payload_press"].get<std::string>()), kNow, kRemote);
    ASSERT_TRUE(refill.command) << refill.error_message;
    EXPECT_EQ(std::get<BottleCmd>(*refill.command).action, BottleAction::refill);
    EXPECT_EQ(core::to_string(std::get<BottleCmd>(*refill.command).pump), std::string(pump));
    std::string tmpl = entities[topic("number", "_size_ml")]["command_template"].get<std::string>();
    tmpl.replace(tmpl.find("{{ value }}"), 11, "750.0");
    const auto set = parse_request(nlohmann::json::parse(tmpl), kNow, kRemote);
    ASSERT_TRUE(set.command) << set.error_message;
    EXPECT_EQ(std::get<BottleCmd>(*set.command).action, BottleAction::set);
    EXPECT_DOUBLE_EQ(std::get<BottleCmd>(*set.command).size_ml, 750);
    EXPECT_EQ(entities[topic("sensor", "_remaining_ml")]["value_template"],
              "{{ value_json.bottles." + std::string(pump) + ".remaining_ml }}");
  }
}

}  // namespace
}  // namespace hydro::app
