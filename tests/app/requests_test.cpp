// Control socket requests: every malformed request is refused with the
// field named; well-formed ones become typed commands.
#include "hydro/app/requests.hpp"

#include <gtest/gtest.h>

#include <ostream>
#include <string>
#include "../param_name.hpp"

namespace {

using hydro::app::parse_request;
using nlohmann::json;

constexpr std::int64_t kNow = 1714564800000;

struct BadRequest {
  const char* request;
  const char* code;
  const char* message_part;
  friend void PrintTo(const BadRequest& b, std::ostream* os) { *os << b.request; }
};

class RequestErrors : public ::testing::TestWithParam<BadRequest> {};

TEST_P(RequestErrors, AreRefusedNamingTheField) {
  const auto& p = GetParam();
  const auto r = parse_request(json::parse(p.request), kNow);
  EXPECT_FALSE(r.command);
  EXPECT_EQ(r.error_code, p.code) << r.error_message;
  EXPECT_NE(r.error_message.find(p.message_part), std::string::npos) << r.error_message;
}

INSTANTIATE_TEST_SUITE_P(
    Table, RequestErrors,
    ::testing::Values(
        BadRequest{R"([1,2])", "bad_request", "must be a JSON object"},
        BadRequest{R"("status")", "bad_request", "must be a JSON object"},
        BadRequest{R"({"id":1})", "bad_request", "cmd: is required"},
        BadRequest{R"({"cmd":7})", "bad_request", "cmd: must be a string, not number"},
        BadRequest{R"({"cmd":"explode"})", "unknown_command", "unknown command \"explode\""},
        BadRequest{R"({"cmd":"status","verbose":true})", "bad_request", "verbose: unknown key"},
        BadRequest{R"({"cmd":"pause","now":1})", "bad_request", "now: unknown key"},
        BadRequest{R"({"cmd":"dose","ms":500})", "bad_request", "pump: is required"},
        BadRequest{R"({"cmd":"dose","pump":"ph_sideways","ms":500})", "bad_request",
                   "pump: must be one of ph_up, ph_down, ab_mix, water"},
        BadRequest{R"({"cmd":"dose","pump":3,"ms":500})", "bad_request", "pump: must be a string"},
        BadRequest{R"({"cmd":"dose","pump":"ph_up"})", "bad_request", "exactly one of ms and ml"},
        BadRequest{R"({"cmd":"dose","pump":"ph_up","ms":5,"ml":1})", "bad_request",
                   "exactly one of ms and ml"},
        BadRequest{R"({"cmd":"dose","pump":"ph_up","ms":"500"})", "bad_request",
                   "ms: must be an integer, not string"},
        BadRequest{R"({"cmd":"dose","pump":"ph_up","ms":2.5})", "bad_request",
                   "ms: must be an integer"},
        BadRequest{R"({"cmd":"dose","pump":"ph_up","ms":0})", "bad_request", "ms: must be within"},
        BadRequest{R"({"cmd":"dose","pump":"ph_up","ms":600001})", "bad_request",
                   "ms: must be within"},
        BadRequest{R"({"cmd":"dose","pump":"ph_up","ml":0})", "bad_request",
                   "ml: must be within [0.001, 1e+06], got 0"},
        BadRequest{R"({"cmd":"dose","pump":"ph_up","ml":-3})", "bad_request", "ml: must be within"},
        BadRequest{R"({"cmd":"dose","pump":"ph_up","mss":500})", "bad_request", "mss: unknown key"},
        BadRequest{R"({"cmd":"ack"})", "bad_request", "alarm_id: is required"},
        BadRequest{R"({"cmd":"alerts_test","channel":"my phone"})", "bad_request",
                   "channel: must be 1-32 letters, digits, _ or -, got \"my phone\""},
        BadRequest{R"({"cmd":"alerts_test","channel":""})", "bad_request", "channel: must not be empty"},
        BadRequest{R"({"cmd":"alerts_test","channel":7})", "bad_request", "channel: must be a string"},
        BadRequest{R"({"cmd":"alerts","channel":"x"})", "bad_request", "channel: unknown key"},
        BadRequest{R"({"cmd":"ack","alarm_id":"12"})", "bad_request",
                   "alarm_id: must be an integer"},
        BadRequest{R"({"cmd":"ack","alarm_id":0})", "bad_request", "alarm_id: must be within"},
        BadRequest{R"({"cmd":"set_band"})", "bad_request", "at least one of"},
        BadRequest{R"({"cmd":"set_band","ph_min":"low"})", "bad_request",
                   "ph_min: must be a number"},
        BadRequest{R"({"cmd":"set_band","ph_max":15})", "bad_request", "ph_max: must be within"},
        BadRequest{R"({"cmd":"calibrate","action":"show"})", "bad_request", "sensor: is required"},
        BadRequest{R"({"cmd":"calibrate","sensor":"orp","action":"show"})", "bad_request",
                   "sensor: must be one of ph, tds"},
        BadRequest{R"({"cmd":"calibrate","sensor":"ph","action":"point"})", "bad_request",
                   "value: is required for action point"},
        BadRequest{R"({"cmd":"calibrate","sensor":"ph","action":"save","value":7})",
                   "bad_request", "value: is only used by action point"},
        BadRequest{R"({"cmd":"calibrate","sensor":"ph","action":"point","value":15})",
                   "bad_request", "value: must be within"},
        BadRequest{R"({"cmd":"history","limit":0})", "bad_request", "limit"},
        BadRequest{R"({"cmd":"history","kinds":["gossip"]})", "bad_request", "unknown kind"},
        BadRequest{R"({"cmd":"history","since":5})", "bad_request", "unknown argument 'since'"},
        BadRequest{R"({"cmd":"tune_reset","pump":"water"})", "bad_request",
                   "pump: must be one of ph_up, ph_down, ab_mix"},
        BadRequest{R"({"cmd":"tune_reset","reason":"bottle_swap"})", "bad_request",
                   "pump: is required for reason bottle_swap"},
        BadRequest{R"({"cmd":"tune_reset","pump":"ph_up","reason":"refill"})", "bad_request",
                   "pump: is not used with reason refill"},
        BadRequest{R"({"cmd":"tune_reset","reason":"whim"})", "bad_request", "reason: must be one of"},
        BadRequest{R"({"cmd":"tune_reset","pumps":"ph_up"})", "bad_request", "pumps: unknown key"},
        BadRequest{R"({"cmd":"bottle"})", "bad_request", "action: is required"},
        BadRequest{R"({"cmd":"bottle","action":"set","pump":"ph_up"})", "bad_request",
                   "ml: is required for action set"},
        BadRequest{R"({"cmd":"bottle","action":"set","ml":500})", "bad_request",
                   "pump: is required for actions set and refill"},
        BadRequest{R"({"cmd":"bottle","action":"refill","pump":"water"})", "bad_request",
                   "pump: must be one of ph_up, ph_down, ab_mix"},
        BadRequest{R"({"cmd":"bottle","action":"refill","pump":"ph_up","ml":500})", "bad_request",
                   "ml: is only used by action set"},
        BadRequest{R"({"cmd":"bottle","action":"list","pump":"ph_up"})", "bad_request",
                   "pump: is only used by actions set and refill"},
        BadRequest{R"({"cmd":"bottle","action":"set","pump":"ph_up","ml":0})", "bad_request",
                   "ml: must be within [1, 200000]"},
        BadRequest{R"({"cmd":"bottle","action":"set","pump":"ph_up","ml":"1 L"})", "bad_request",
                   "ml: must be a number"},
        BadRequest{R"({"cmd":"bottle","action":"empty","pump":"ph_up"})", "bad_request",
                   "action: must be one of"}),
    [](const auto& i) { return hydro::test::param_name(i.param.message_part, i.index); });

// Issue 20, item 1: a name cut inside a multi-byte character made the error
// invalid UTF-8, and the strict dump of the reply aborted hydrod. Names are
// echoed cut on a character boundary, with control characters escaped.
TEST(Requests, EchoedNamesStayValidUtf8OnOneLine) {
  const std::string a31(31, 'a');
  const struct {
    json request;
    std::string message;
  } cases[] = {
      {{{"cmd", "dose"}, {"pump", a31 + "\xe2\x82\xac"}, {"ms", 100}},
       "pump: must be one of ph_up, ph_down, ab_mix, water, got \"" + a31 + "...\""},
      {{{"cmd", a31 + "\xe2\x82\xac"}}, "unknown command \"" + a31 + "...\""},
      {{{"cmd", "dose"}, {"pump", "x\ny"}, {"ms", 100}},
       "pump: must be one of ph_up, ph_down, ab_mix, water, got \"x\\x0ay\""},
      {{{"cmd", std::string("p\0", 2)}}, "unknown command \"p\\x00\""},
  };
  for (const auto& c : cases) {
    const auto r = parse_request(c.request, kNow);
    ASSERT_FALSE(r.command);
    EXPECT_EQ(r.error_message.substr(0, c.message.size()), c.message);
    EXPECT_NO_THROW((void)json(r.error_message).dump()) << r.error_message;
  }
}

TEST(Requests, TuneResetIsTyped) {
  auto r = parse_request(json::parse(R"({"cmd":"tune_reset","pump":"ab_mix","reason":"bottle_swap"})"), kNow);
  ASSERT_TRUE(r.command) << r.error_message;
  const auto& t = std::get<hydro::app::TuneResetCmd>(*r.command);
  EXPECT_EQ(t.pump, hydro::core::Pump::ab_mix);
  EXPECT_EQ(t.reason, hydro::app::TuneResetReason::bottle_swap);
  r = parse_request(json::parse(R"({"cmd":"tune_reset"})"), kNow);
  ASSERT_TRUE(r.command) << r.error_message;
  EXPECT_FALSE(std::get<hydro::app::TuneResetCmd>(*r.command).pump);
}

TEST(Requests, BottleIsTyped) {
  auto r = parse_request(json::parse(R"({"cmd":"bottle","action":"set","pump":"ph_down","ml":750.5})"), kNow);
  ASSERT_TRUE(r.command) << r.error_message;
  const auto& b = std::get<hydro::app::BottleCmd>(*r.command);
  EXPECT_EQ(b.action, hydro::app::BottleAction::set);
  EXPECT_EQ(b.pump, hydro::core::Pump::ph_down);
  EXPECT_DOUBLE_EQ(b.size_ml, 750.5);
  r = parse_request(json::parse(R"({"cmd":"bottle","action":"refill","pump":"ab_mix"})"), kNow,
                    hydro::app::Origin{.remote = true});
  ASSERT_TRUE(r.command) << "bottle is a remote command: " << r.error_message;
  EXPECT_EQ(std::get<hydro::app::BottleCmd>(*r.command).action, hydro::app::BottleAction::refill);
}

TEST(Requests, IdIsEchoedEvenOnErrors) {
  auto r = parse_request(json::parse(R"({"id":{"x":[1]},"cmd":"nope"})"), kNow);
  EXPECT_EQ(r.id, json::parse(R"({"x":[1]})"));
  r = parse_request(json::parse(R"({"cmd":"status"})"), kNow);
  EXPECT_TRUE(r.id.is_null());
  ASSERT_TRUE(r.command);
  EXPECT_TRUE(std::holds_alternative<hydro::app::StatusCmd>(*r.command));
}

TEST(Requests, AlertsTestNamesOneChannelOrEvery) {
  auto r = parse_request(json::parse(R"({"cmd":"alerts_test","channel":"phone_2"})"), kNow);
  ASSERT_TRUE(r.command) << r.error_message;
  EXPECT_EQ(std::get<hydro::app::AlertsTestCmd>(*r.command).channel, "phone_2");
  r = parse_request(json::parse(R"({"cmd":"alerts_test"})"), kNow, {true});
  ASSERT_TRUE(r.command) << r.error_message;
  EXPECT_FALSE(std::get<hydro::app::AlertsTestCmd>(*r.command).channel);
  // The listing is the socket's, as status is.
  r = parse_request(json::parse(R"({"cmd":"alerts"})"), kNow, {true});
  EXPECT_EQ(r.error_code, "unknown_command");
}

TEST(Requests, DoseIsTyped) {
  auto r = parse_request(json::parse(R"({"id":3,"cmd":"dose","pump":"ab_mix","ms":1500})"), kNow);
  ASSERT_TRUE(r.command) << r.error_message;
  const auto& d = std::get<hydro::app::DoseCmd>(*r.command);
  EXPECT_EQ(d.pump, hydro::core::Pump::ab_mix);
  EXPECT_EQ(d.pulse_ms, 1500);
  EXPECT_FALSE(d.volume_ml);

  r = parse_request(json::parse(R"({"cmd":"dose","pump":"ph_down","ml":2.5})"), kNow);
  ASSERT_TRUE(r.command) << r.error_message;
  const auto& ml = std::get<hydro::app::DoseCmd>(*r.command);
  EXPECT_EQ(ml.pump, hydro::core::Pump::ph_down);
  EXPECT_FALSE(ml.pulse_ms);
  EXPECT_EQ(ml.volume_ml, 2.5);
}

TEST(Requests, BandCalibrateAckHistoryAreTyped) {
  auto r = parse_request(json::parse(R"({"cmd":"set_band","ph_min":5.8})"), kNow);
  ASSERT_TRUE(r.command) << r.error_message;
  const auto& b = std::get<hydro::app::SetBandCmd>(*r.command);
  EXPECT_EQ(b.change.ph_min, 5.8);
  EXPECT_FALSE(b.change.ph_max);

  r = parse_request(json::parse(R"({"cmd":"calibrate","sensor":"tds","action":"point","value":707})"),
                    kNow);
  ASSERT_TRUE(r.command) << r.error_message;
  const auto& c = std::get<hydro::app::CalibrateCmd>(*r.command);
  EXPECT_EQ(c.sensor, hydro::app::CalSensor::tds);
  EXPECT_EQ(c.action, hydro::app::CalAction::point);
  EXPECT_EQ(c.value, 707);

  r = parse_request(json::parse(R"({"cmd":"ack","alarm_id":12})"), kNow);
  ASSERT_TRUE(r.command) << r.error_message;
  EXPECT_EQ(std::get<hydro::app::AckCmd>(*r.command).alarm_id, 12);

  r = parse_request(json::parse(R"({"cmd":"history","kinds":["doses"],"limit":5})"), kNow);
  ASSERT_TRUE(r.command) << r.error_message;
  const auto& h = std::get<hydro::app::HistoryCmd>(*r.command).query;
  EXPECT_EQ(h.until_ms, kNow);
  EXPECT_EQ(h.limit, 5u);
  EXPECT_EQ(h.kinds.size(), 1u);
}

}  // namespace
