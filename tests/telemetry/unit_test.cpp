// Pure parts of telemetry: config parsing, command validation, payloads.
#include "hydro/common/reply.hpp"
#include "hydro/telemetry/command.hpp"
#include "hydro/telemetry/payloads.hpp"
#include "support.hpp"

#include <gtest/gtest.h>

#include <ostream>
#include "../param_name.hpp"

namespace hydro::telemetry::test {
namespace {

using nlohmann::json;

// ---- config ----

TEST(TelemetryConfig, DefaultsAreDisabled) {
  const auto c = parse_config(json::object());
  EXPECT_FALSE(c.mqtt.enabled);
  EXPECT_FALSE(c.blynk.enabled);
  EXPECT_FALSE(c.mqtt.commands_enabled);
  EXPECT_EQ(c.mqtt.state_interval_s, 300);
  EXPECT_EQ(c.mqtt.connection.url, "tcp://localhost:1883");
  EXPECT_EQ(c.mqtt.connection.client_id, "hydroctl-rack1");
  EXPECT_EQ(c.mqtt.base_topic(), "hydroctl/rack1");
  EXPECT_EQ(c.blynk.connection.url, "ssl://blynk.cloud:8883");
  EXPECT_EQ(c.blynk.connection.username, "device");
  EXPECT_EQ(c.blynk.datastreams.at("ph").pointer, "/ph");
  EXPECT_EQ(c.blynk.datastreams.at("paused").type, BlynkDatastream::Type::automatic);
  // Blynk's recommended keep-alive; MQTT keeps its own.
  EXPECT_EQ(c.blynk.connection.keepalive_s, 45);
  EXPECT_EQ(c.mqtt.connection.keepalive_s, 30);
}

TEST(TelemetryConfig, BlynkKeepaliveAndBooleanDatastreams) {
  const auto c = parse_config(
      {{"blynk",
        {{"keepalive_s", 20},
         {"datastreams", {{"ph", "/ph"}, {"paused", {{"pointer", "/paused"}, {"type", "boolean"}}},
                          {"alarm", {{"pointer", "/alarm_active"}, {"type", "auto"}}}}}}}});
  EXPECT_EQ(c.blynk.connection.keepalive_s, 20);
  using T = BlynkDatastream::Type;
  EXPECT_EQ(c.blynk.datastreams.at("ph"), (BlynkDatastream{"/ph", T::automatic}));
  EXPECT_EQ(c.blynk.datastreams.at("paused"), (BlynkDatastream{"/paused", T::boolean}));
  EXPECT_EQ(c.blynk.datastreams.at("alarm"), (BlynkDatastream{"/alarm_active", T::automatic}));
}

TEST(TelemetryConfig, UrlSchemesMapToPaho) {
  const auto c = parse_config({{"mqtt", {{"url", "mqtts://broker.lan:8883"}}}});
  EXPECT_EQ(c.mqtt.connection.url, "ssl://broker.lan:8883");
  EXPECT_TRUE(c.mqtt.connection.tls.enabled);
}

struct BadConfig {
  json root;
  std::string expected;  // part of the error text
};
// ctest lists a case by this, not as a dump of its bytes.
void PrintTo(const BadConfig& c, std::ostream* os) { *os << c.expected; }

class TelemetryConfigErrors : public ::testing::TestWithParam<BadConfig> {};

TEST_P(TelemetryConfigErrors, NamesThePath) {
  try {
    parse_config(GetParam().root);
    FAIL() << "accepted " << GetParam().root.dump();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(GetParam().expected), std::string::npos) << e.what();
  }
}

INSTANTIATE_TEST_SUITE_P(
    Table, TelemetryConfigErrors,
    ::testing::Values(
        BadConfig{{{"mqtt", {{"url", "http://x:1"}}}}, "mqtt.url: must look like"},
        BadConfig{{{"mqtt", {{"url", "mqtt://x:70000"}}}}, "mqtt.url"},
        // The same std::regex recursion (tests/fuzz telemetry_blynk) in `config check`.
        BadConfig{{{"mqtt", {{"url", "mqtt://" + std::string(200'000, 'h') + ":1883"}}}},
                  "mqtt.url: is 200012 characters long; a broker URL has at most 300"},
        BadConfig{{{"mqtt", {{"device_id", "a/b"}}}}, "mqtt.device_id"},
        BadConfig{{{"mqtt", {{"topic_prefix", "a/#"}}}}, "mqtt.topic_prefix"},
        BadConfig{{{"mqtt", {{"passwrd", "x"}}}}, "mqtt.passwrd: unknown key"},
        BadConfig{{{"mqtt", {{"password", "x"}}}}, "mqtt.username: is required"},
        BadConfig{{{"mqtt", {{"state_interval_s", 0}}}}, "mqtt.state_interval_s"},
        BadConfig{{{"mqtt", {{"reconnect_min_s", 10}, {"reconnect_max_s", 5}}}}, "mqtt.reconnect_max_s"},
        BadConfig{{{"mqtt", {{"tls", {{"ca_file", "/nonexistent/ca.crt"}}}}}}, "mqtt.tls.ca_file"},
        BadConfig{{{"mqtt", {{"url", "mqtts://h:1"}, {"tls", {{"cert_file", "/etc/hostname"}}}}}},
                  "cert_file and key_file must be given together"},
        BadConfig{{{"mqtt", {{"homeassistant", {{"dose_unit", "s"}}}}}}, "mqtt.homeassistant.dose_unit"},
        BadConfig{{{"blynk", {{"enabled", true}}}}, "blynk.auth_token: is required"},
        BadConfig{{{"blynk", {{"datastreams", {{"ph", "ph"}}}}}}, "blynk.datastreams.ph: must be a JSON pointer"},
        BadConfig{{{"blynk", {{"datastreams", {{"ph", 5}}}}}}, "blynk.datastreams.ph: must be a string, not number"},
        BadConfig{{{"blynk", {{"datastreams", {{"p", {{"pointer", "paused"}}}}}}}},
                  "blynk.datastreams.p.pointer: must be a JSON pointer"},
        BadConfig{{{"blynk", {{"datastreams", {{"p", {{"type", "boolean"}}}}}}}},
                  "blynk.datastreams.p.pointer: is required"},
        BadConfig{{{"blynk", {{"datastreams", {{"p", {{"pointer", "/paused"}, {"type", "bool"}}}}}}}},
                  "blynk.datastreams.p.type: must be one of auto, boolean"},
        BadConfig{{{"blynk", {{"datastreams", {{"p", {{"pointer", "/paused"}, {"typ", "boolean"}}}}}}}},
                  "blynk.datastreams.p.typ: unknown key"},
        BadConfig{{{"blynk", {{"keepalive_s", 1}}}}, "blynk.keepalive_s"},
        BadConfig{{{"blynk", {{"controls", {{"v1", {{"command", "reboot"}}}}}}}}, "blynk.controls.v1.command"},
        BadConfig{{{"blynk", {{"controls", {{"v1", {{"command", "dose_ms"}}}}}}}},
                  "blynk.controls.v1.pump: is required"}),
    [](const auto& i) { return hydro::test::param_name(i.param.expected, i.index); });

TEST(TelemetryConfig, PasswordFileMustNotBeWorldReadable) {
  TempDir d;
  write_file(d.path / "pw", "s3cret-value\n",
             fs::perms::owner_read | fs::perms::owner_write | fs::perms::others_read);
  try {
    parse_config({{"mqtt", {{"username", "u"}, {"password_file", (d.path / "pw").string()}}}});
    FAIL();
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("mqtt.password_file"), std::string::npos) << what;
    EXPECT_NE(what.find("readable by every user"), std::string::npos) << what;
    EXPECT_EQ(what.find("s3cret"), std::string::npos) << "the secret leaked: " << what;
  }
  fs::permissions(d.path / "pw", fs::perms::owner_read | fs::perms::owner_write,
                  fs::perm_options::replace);
  const auto c = parse_config({{"mqtt", {{"username", "u"}, {"password_file", (d.path / "pw").string()}}}});
  EXPECT_EQ(c.mqtt.connection.password, "s3cret-value");
}

// A device or a huge file is refused before it is read: /dev/zero (or a
// gigabyte file given by mistake) was read until memory ran out.
TEST(TelemetryConfig, PasswordFileThatIsNoSmallRegularFileIsRefusedUnread) {
  TempDir d;
  const auto owner_only = fs::perms::owner_read | fs::perms::owner_write;
  write_file(d.path / "huge", std::string(1 << 20, 'x'), owner_only);
  const struct {
    std::string file;
    std::string words;
  } cases[] = {
      {"/dev/zero", "\"/dev/zero\" is not a regular file"},
      {d.path.string(), "is not a regular file"},
      {(d.path / "huge").string(), "is 1048576 bytes; a secret file holds at most 4096"},
  };
  for (const auto& c : cases) {
    try {
      parse_config({{"mqtt", {{"username", "u"}, {"password_file", c.file}}}});
      ADD_FAILURE() << c.file << " accepted";
    } catch (const std::runtime_error& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("mqtt.password_file"), std::string::npos) << what;
      EXPECT_NE(what.find(c.words), std::string::npos) << what;
    }
  }
  write_file(d.path / "pw", std::string(4096, 'p'), owner_only);
  const auto c = parse_config({{"mqtt", {{"username", "u"}, {"password_file", (d.path / "pw").string()}}}});
  EXPECT_EQ(c.mqtt.connection.password.size(), 4096u) << "the bound itself is allowed";
}

// ---- commands ----

// The envelope only: what a command may be and its fields are the
// dispatcher's, from the one command table (tests/app/remote_commands_test.cpp
// runs both stages together).
struct CommandCase {
  std::string payload;
  std::string message;  // part of the error; "" = valid
};
// ctest lists a case by this, not as a dump of its bytes.
void PrintTo(const CommandCase& c, std::ostream* os) { *os << c.payload; }

class CommandEnvelope : public ::testing::TestWithParam<CommandCase> {};

TEST_P(CommandEnvelope, Table) {
  const auto& c = GetParam();
  const auto v = validate_command_text(c.payload);
  if (c.message.empty()) {
    ASSERT_TRUE(v.ok()) << v.error_message;
    EXPECT_FALSE(v.request->contains("ts"));
    EXPECT_TRUE(v.request->contains("id"));
    return;
  }
  ASSERT_FALSE(v.ok());
  EXPECT_EQ(v.error_code, "bad_request");
  EXPECT_NE(v.error_message.find(c.message), std::string::npos) << v.error_message;
}

INSTANTIATE_TEST_SUITE_P(
    Table, CommandEnvelope,
    ::testing::Values(
        CommandCase{R"({"id":1,"cmd":"dose","pump":"ph_up","ms":500})", ""},
        CommandCase{R"({"cmd":"resume","id":7})", ""},
        CommandCase{R"({"cmd":"dose",)", "not valid JSON"},
        CommandCase{R"([1,2])", "must be a JSON object"},
        CommandCase{R"({"cmd":"dose","pump":"ph_up","ml":1e400})", "not valid JSON"},
        CommandCase{R"({"cmd":"pause","id":{"x":1}})", "id must be"},
        CommandCase{R"({"cmd":"pause","id":")" + std::string(65, 'x') + R"("})", "id must be"},
        CommandCase{R"({"cmd":"pause","ts":1765760000.5})", ""},
        CommandCase{R"({"cmd":"pause","ts":"now"})", "ts must be a number"},
        CommandCase{R"({"cmd":"dose","pump":"ph_up","ms":1e999})", "number overflow parsing '1e999'"}),
    [](const auto& i) { return hydro::test::param_name(i.param.payload, i.index); });

TEST(CommandValidation, StalenessNeedsRetainOrAnOldStamp) {
  const Freshness mqtt{10, 0};
  EXPECT_EQ(command_staleness(Delivery(), 1000, mqtt), std::nullopt);
  EXPECT_EQ(command_staleness(Delivery(false, 995.0), 1000, mqtt), std::nullopt);
  EXPECT_EQ(command_staleness(Delivery(false, 1010.0), 1000, mqtt), std::nullopt);
  EXPECT_NE(command_staleness(Delivery(true), 1000, mqtt)->find("retained command not executed"),
            std::string::npos);
  EXPECT_EQ(*command_staleness(Delivery(false, 971.0), 1000, mqtt),
            "command stamped ts=971.0 is 29 s old; commands older than mqtt.max_command_age_s (10 "
            "s) are not executed");
  EXPECT_TRUE(command_staleness(Delivery(false, 1011.0), 1000, mqtt));  // a clock far ahead
  // MQTT has no sync window: a command just after subscribing runs.
  EXPECT_EQ(command_staleness(Delivery(false, std::nullopt, 0.1), 1000, mqtt), std::nullopt);
}

// Blynk writes carry no stamp; a write just after subscribing is the server's
// state sync (issue 20, item 5).
TEST(CommandValidation, ABlynkWriteInTheSyncWindowOrRetainedIsStale) {
  const Freshness blynk{10, 5};
  EXPECT_EQ(
      *command_staleness(Delivery(false, std::nullopt, 0.5), 1000, blynk),
      "write not executed: it came 0.5 s after subscribing, within blynk.sync_window_s (5 s), "
      "when the server replays stored values (its state sync at connect), not a new command; "
      "send it again");
  EXPECT_EQ(command_staleness(Delivery(false, std::nullopt, 5.0), 1000, blynk), std::nullopt);
  EXPECT_NE(command_staleness(Delivery(true, std::nullopt, 60), 1000, blynk)->find("retained"),
            std::string::npos);
  const Freshness off{10, 0};
  EXPECT_EQ(command_staleness(Delivery(false, std::nullopt, 0), 1000, off), std::nullopt);
}

// Issue 20, item 8: QoS 1 redelivers, a sender retries; an id runs once.
TEST(RecentCommands, AnIdRunsOnceWithinTheWindowAndTheMemoryIsBounded) {
  RecentCommands recent(3, 600);
  const nlohmann::json ok = {{"id", "a"}, {"ok", true}, {"result", {{"dose_id", 7}}}};
  EXPECT_FALSE(recent.duplicate("a", 100));
  recent.ran("a", ok, 100);
  const auto dup = recent.duplicate("a", 102.5);
  ASSERT_TRUE(dup);
  EXPECT_EQ((*dup)["ok"], false);
  EXPECT_EQ((*dup)["id"], "a");
  EXPECT_EQ((*dup)["error"]["code"], "duplicate");
  EXPECT_EQ((*dup)["error"]["message"],
            "command id \"a\" already ran 2.5 s ago and is not run again (ids are remembered for "
            "600 s); its reply is in \"original\"");
  EXPECT_EQ((*dup)["original"], ok);
  // 1 and "1" are different ids; the window passes.
  EXPECT_FALSE(recent.duplicate(1, 103));
  EXPECT_FALSE(recent.duplicate("a", 701));
  // Refused by the daemon: remembered; not understood: not (a corrected one may follow).
  recent.ran(2, error_reply(2, "refused", "daily cap"), 800);
  EXPECT_TRUE(recent.duplicate(2, 801));
  recent.ran(3, error_reply(3, "bad_request", "ms: must be an integer"), 800);
  recent.ran(4, error_reply(4, "unknown_command", "unknown command"), 800);
  EXPECT_FALSE(recent.duplicate(3, 801));
  EXPECT_FALSE(recent.duplicate(4, 801));
  // At most `capacity` ids: the oldest goes first.
  for (int id = 10; id < 20; ++id) recent.ran(id, ok, 900);
  EXPECT_EQ(recent.size(), 3u);
  EXPECT_FALSE(recent.duplicate(16, 901));
  EXPECT_TRUE(recent.duplicate(19, 901));
  // No id, or one of hydrod's button ids (the same at every press): never a duplicate.
  for (const nlohmann::json& id :
       {nlohmann::json(), nlohmann::json("ha-pause"), nlohmann::json("blynk-dose_up")}) {
    recent.ran(id, ok, 900);
    EXPECT_FALSE(recent.duplicate(id, 901)) << id;
  }
}

TEST(CommandValidation, OversizedPayloadIsRejectedBeforeParsing) {
  const std::string big = R"({"cmd":"pause","pad":")" + std::string(2000, 'x') + "\"}";
  const auto v = validate_command_text(big);
  ASSERT_FALSE(v.ok());
  EXPECT_EQ(v.error_code, "bad_request");
  EXPECT_NE(v.error_message.find("the limit is 1024"), std::string::npos);
}

TEST(CommandValidation, KeepsTheIdForTheReply) {
  const auto v = validate_command_text(R"({"id":"r-9","cmd":"dose","ts":"x"})");
  EXPECT_EQ(v.id, "r-9");
  const auto r = error_reply(v.id, v.error_code, v.error_message);
  EXPECT_EQ(r["id"], "r-9");
  EXPECT_EQ(r["ok"], false);
  EXPECT_EQ(r["error"]["code"], "bad_request");
}

// ---- payloads ----

TEST(SignificantChange, Table) {
  const json base = {{"ph", 6.0}, {"tds_ppm", 800}, {"temperature_c", 24.0}, {"volume_l", 20.0},
                     {"pumps", {{"ph_up", {{"on", false}, {"remaining_ms", 0}}}}},
                     {"cycle", {{"state", "measure"}, {"next_step_in_s", 30}}},
                     {"paused", false}, {"alarms", json::array()}, {"alarm_active", false},
                     {"link", {{"up", true}, {"crc_errors", 0}}}};
  struct Case {
    const char* pointer;
    json value;
    bool significant;
  };
  const std::vector<Case> cases = {
      {"/ph", 6.03, false},          {"/ph", 6.1, true},
      {"/ph", nullptr, true},        {"/tds_ppm", 805, false},
      {"/tds_ppm", 815, true},       {"/temperature_c", 24.4, false},
      {"/volume_l", 19.4, true},     {"/pumps/ph_up/on", true, true},
      {"/pumps/ph_up/remaining_ms", 300, false},
      {"/cycle/state", "dose", true}, {"/cycle/next_step_in_s", 29, false},
      {"/paused", true, true},       {"/alarm_active", true, true},
      {"/link/up", false, true},     {"/link/crc_errors", 3, false},
  };
  for (const auto& c : cases) {
    json next = base;
    next[json::json_pointer(c.pointer)] = c.value;
    EXPECT_EQ(significant_change(base, next), c.significant) << c.pointer << " = " << c.value;
  }
  EXPECT_TRUE(significant_change(nullptr, base));
}

TEST(BlynkPayloads, BatchMapsPointersAndSkipsUnknown) {
  const json state = {{"ph", 6.2}, {"tds_ppm", nullptr}, {"paused", true},
                      {"today", {{"ph_up", {{"ml", 3.5}}}}}};
  const auto b = blynk_batch(state, {{"v_ph", {"/ph"}}, {"v_tds", {"/tds_ppm"}}, {"v_pause", {"/paused"}},
                                     {"v_up", {"/today/ph_up/ml"}}, {"v_none", {"/nope"}}});
  EXPECT_EQ(b, (json{{"v_ph", 6.2}, {"v_pause", 1}, {"v_up", 3.5}}));
}

// Blynk wants true/false for a Boolean datastream and refuses other types.
TEST(BlynkPayloads, BooleanDatastreamsGetTrueAndFalse) {
  const json state = {{"paused", true}, {"alarm_active", false}, {"one", 1}, {"zero", 0},
                      {"ph", 6.2}, {"state", "mix"}, {"none", nullptr}};
  const auto boolean = BlynkDatastream::Type::boolean;
  const auto b = blynk_batch(state, {{"p", {"/paused", boolean}}, {"a", {"/alarm_active", boolean}},
                                     {"p01", {"/paused"}}, {"one", {"/one", boolean}},
                                     {"zero", {"/zero", boolean}}, {"ph", {"/ph", boolean}},
                                     {"s", {"/state", boolean}}, {"n", {"/none", boolean}}});
  EXPECT_EQ(b, (json{{"p", true}, {"a", false}, {"p01", 1}, {"one", true}, {"zero", false}}));
  EXPECT_TRUE(b["p"].is_boolean());
  EXPECT_TRUE(b["p01"].is_number_integer());
}

TEST(BlynkPayloads, DownlinkWritesBecomeCommands) {
  using K = BlynkControl::Kind;
  EXPECT_EQ(*blynk_downlink_command({K::pause, ""}, "sw", "1").request,
            (json{{"id", "blynk-sw"}, {"cmd", "pause"}}));
  EXPECT_EQ((*blynk_downlink_command({K::pause, ""}, "sw", "0").request)["cmd"], "resume");
  EXPECT_EQ(*blynk_downlink_command({K::dose_ms, "ph_up"}, "d", "500").request,
            (json{{"id", "blynk-d"}, {"cmd", "dose"}, {"pump", "ph_up"}, {"ms", 500}}));
  EXPECT_EQ((*blynk_downlink_command({K::dose_ml, "ab_mix"}, "d", "2.5").request)["ml"], 2.5);
  EXPECT_FALSE(blynk_downlink_command({K::pause, ""}, "sw", "2").request);
  EXPECT_FALSE(blynk_downlink_command({K::dose_ms, "ph_up"}, "d", "abc").request);
  EXPECT_FALSE(blynk_downlink_command({K::dose_ms, "ph_up"}, "d", "").request);
  EXPECT_FALSE(blynk_downlink_command({K::dose_ms, "ph_up"}, "d", "5 0").request);
  // Issue 20, item 1: the value is echoed printable, valid UTF-8 and on one line.
  for (const std::string& bad : {std::string("abc\xff"), std::string("1\n2"), std::string("5\0", 2),
                                 std::string(31, '1') + "\xe2\x82\xac"}) {
    const auto dc = blynk_downlink_command({K::dose_ms, "ph_up"}, "d", bad);
    ASSERT_FALSE(dc.request);
    EXPECT_NO_THROW((void)error_reply("blynk-d", "bad_request", dc.error).dump()) << dc.error;
    EXPECT_EQ(dc.error.find_first_of(std::string("\n\0", 2)), std::string::npos) << dc.error;
  }
  EXPECT_EQ(blynk_downlink_command({K::dose_ms, "ph_up"}, "d", "abc\xff").error,
            "datastream d: value \"abc\\xff\" is not a number");
  // A fraction passes the envelope and reaches the dispatcher, which
  // rejects it for ms (tests/app/remote_commands_test.cpp, "ms":500.5).
  auto frac = blynk_downlink_command({K::dose_ms, "ph_up"}, "d", "500.5");
  ASSERT_TRUE(frac.request);
  EXPECT_EQ((*validate_command(*frac.request).request)["ms"], 500.5);
}

TEST(BlynkPayloads, Redirect) {
  EXPECT_EQ(parse_redirect("mqtts://fra1.blynk.cloud:8883", false, 8883), "ssl://fra1.blynk.cloud:8883");
  EXPECT_EQ(parse_redirect("fra1.blynk.cloud:443", true, 8883), "ssl://fra1.blynk.cloud:443");
  EXPECT_EQ(parse_redirect("fra1.blynk.cloud", true, 8883), "ssl://fra1.blynk.cloud:8883");
  EXPECT_EQ(parse_redirect("mqtt://h:1883", true, 8883), "tcp://h:1883");
  EXPECT_FALSE(parse_redirect("", true, 8883));
  EXPECT_FALSE(parse_redirect("mqtts://h:99999", true, 8883));
  EXPECT_FALSE(parse_redirect("http://h:1", true, 8883));
}

// Found with the telemetry_blynk fuzz target (tests/fuzz): std::regex recursed once per
// character, so a 100 KB downlink/redirect crashed hydrod (stack overflow).
TEST(BlynkPayloads, LongRedirectIsRefusedNotACrash) {
  EXPECT_FALSE(parse_redirect(std::string(200'000, 'a'), true, 8883));
  const std::string longest(kMaxBrokerUrlLength - 5, 'h');
  EXPECT_EQ(parse_redirect(longest + ":1883", false, 8883), "tcp://" + longest + ":1883");
  EXPECT_FALSE(parse_redirect(longest + ":18830", false, 8883));
}

}  // namespace
}  // namespace hydro::telemetry::test
