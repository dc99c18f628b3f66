// Telemetry against a real mosquitto: state, events, availability and last
// will, Home Assistant discovery, remote commands, TLS and authentication.
#include "hydro/app/requests.hpp"
#include "hydro/common/reply.hpp"
#include "hydro/telemetry/telemetry.hpp"
#include "support.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <mutex>
#include <set>
#include <thread>

namespace hydro::telemetry::test {
namespace {

using nlohmann::json;

json sample_state(double ph = 6.1) {
  return {{"ph", ph}, {"tds_ppm", 812}, {"temperature_c", 24.5}, {"volume_l", 19.8},
          {"readings_age_s", 1},
          {"pumps", {{"ph_up", {{"on", false}, {"remaining_ms", 0}}},
                     {"ph_down", {{"on", false}, {"remaining_ms", 0}}},
                     {"ab_mix", {{"on", false}, {"remaining_ms", 0}}},
                     {"water", {{"on", false}, {"remaining_ms", 0}}}}},
          {"cycle", {{"state", "measure"}, {"next_step_in_s", 12}}},
          {"paused", false},
          {"today", {{"ph_up", {{"ms", 1500}, {"ml", 2.5}}},
                     {"ph_down", {{"ms", 0}, {"ml", 0}}},
                     {"ab_mix", {{"ms", 3000}, {"ml", 5}}}}},
          {"alarms", json::array()}, {"alarm_active", false},
          {"link", {{"up", true}, {"port", "/dev/pts/3"}, {"crc_errors", 0}, {"naks", 0},
                    {"retransmits", 0}, {"timeouts", 0}, {"reconnects", 0}}}};
}

json event(int seq) {
  return {{"seq", seq}, {"time", "2024-05-01T10:00:00Z"}, {"type", "dose_finished"},
          {"pump", "ph_up"}, {"pulse_ms", 500}, {"volume_ml", 0.8}, {"reason", "test"}};
}

// Records every request the "dispatcher" sees.
// The dispatcher's first step as hydrod runs it (a remote origin, limits
// 60000 ms / 100 mL): what it parses is recorded and answered ok, the rest
// gets its error, as from hydrod.
struct Handler {
  std::mutex mu;
  std::vector<json> calls;
  CommandHandler fn() {
    return [this](const json& req) {
      const auto parsed = app::parse_request(req, 0, app::Origin{true, 60000, 100});
      if (!parsed.command) return error_reply(parsed.id, parsed.error_code, parsed.error_message);
      std::lock_guard lk(mu);
      calls.push_back(req);
      return json{{"id", req["id"]}, {"ok", true}, {"result", {{"done", req["cmd"]}}}};
    };
  }
  std::size_t count() {
    std::lock_guard lk(mu);
    return calls.size();
  }
};

// One Telemetry on its own io thread, against `broker`.
struct Rig {
  Rig(const json& mqtt, const fs::path& state_dir, CommandHandler h = nullptr) {
    cfg = parse_config({{"mqtt", mqtt}});
    tel = io.run([&] {
      auto t = std::make_unique<Telemetry>(io.io, cfg, state_dir, std::move(h));
      t->start();
      return t;
    });
  }
  ~Rig() {
    io.run([&] { tel.reset(); });
  }
  json health() { return io.run([&] { return tel->health(); }); }
  bool connected() { return health()["mqtt"]["connected"].get<bool>(); }
  TelemetryConfig cfg;
  IoThread io;
  std::unique_ptr<Telemetry> tel;
};

json base_mqtt(const Broker& b) {
  return {{"enabled", true}, {"url", b.url()}, {"device_id", "t1"},
          {"reconnect_min_s", 1}, {"reconnect_max_s", 2}, {"state_min_interval_s", 0}};
}

TEST(TelemetryMqtt, StateEventsAndAvailability) {
  Broker broker;
  TempDir state;
  Client sub(broker.url());
  sub.subscribe("hydroctl/t1/#");
  Rig rig(base_mqtt(broker), state.path);
  auto online = sub.wait("hydroctl/t1/availability");
  ASSERT_TRUE(online);
  EXPECT_EQ((*online)->to_string(), "online");

  rig.io.run([&] { rig.tel->publish_state(sample_state()); });
  auto st = sub.wait("hydroctl/t1/state");
  ASSERT_TRUE(st);
  EXPECT_EQ(json::parse((*st)->to_string()), sample_state());
  EXPECT_EQ((*st)->get_qos(), 1);

  // An insignificant change is not published before the interval; a significant one is.
  rig.io.run([&] { rig.tel->publish_state(sample_state(6.11)); });
  rig.io.run([&] { rig.tel->publish_state(sample_state(6.5)); });
  auto st2 = sub.wait("hydroctl/t1/state");
  ASSERT_TRUE(st2);
  EXPECT_EQ(json::parse((*st2)->to_string())["ph"], 6.5);

  rig.io.run([&] {
    for (int i = 1; i <= 3; ++i) rig.tel->publish_event(event(i));
  });
  for (int i = 1; i <= 3; ++i) {
    auto ev = sub.wait("hydroctl/t1/event");
    ASSERT_TRUE(ev) << "event " << i;
    EXPECT_EQ(json::parse((*ev)->to_string()), event(i));
    EXPECT_EQ((*ev)->get_qos(), 1);
    EXPECT_FALSE((*ev)->is_retained());
  }

  // A late subscriber gets the retained state and availability.
  Client late(broker.url());
  late.subscribe("hydroctl/t1/state");
  late.subscribe("hydroctl/t1/availability");
  auto rs = late.wait("hydroctl/t1/state");
  ASSERT_TRUE(rs);
  EXPECT_TRUE((*rs)->is_retained());
  EXPECT_EQ(json::parse((*rs)->to_string())["ph"], 6.5);
  auto ra = late.wait("hydroctl/t1/availability");
  ASSERT_TRUE(ra);
  EXPECT_TRUE((*ra)->is_retained());

  // A clean stop says offline.
  rig.io.run([&] { rig.tel->stop(); });
  auto off = sub.wait("hydroctl/t1/availability");
  ASSERT_TRUE(off);
  EXPECT_EQ((*off)->to_string(), "offline");
}

TEST(TelemetryMqtt, LastWillWhenTheProcessDies) {
  Broker broker;
  TempDir dir;
  write_file(dir.path / "config.json", json{{"mqtt", base_mqtt(broker)}}.dump());
  Client sub(broker.url());
  sub.subscribe("hydroctl/t1/availability");
  Probe probe(dir.path / "config.json", dir.path / "state");
  auto online = sub.wait("hydroctl/t1/availability");
  ASSERT_TRUE(online);
  EXPECT_EQ((*online)->to_string(), "online");
  probe.kill9();
  auto will = sub.wait("hydroctl/t1/availability");
  ASSERT_TRUE(will) << broker.log();
  EXPECT_EQ((*will)->to_string(), "offline");
  Client late(broker.url());
  late.subscribe("hydroctl/t1/availability");
  auto retained = late.wait("hydroctl/t1/availability");
  ASSERT_TRUE(retained);
  EXPECT_EQ((*retained)->to_string(), "offline");
  EXPECT_TRUE((*retained)->is_retained());
}

json wait_json(Client& c, const std::string& topic) {
  auto m = c.wait(topic);
  if (!m) throw std::runtime_error("nothing on " + topic);
  return json::parse((*m)->to_string());
}

TEST(TelemetryMqtt, HomeAssistantDiscoveryFieldByField) {
  Broker broker;
  TempDir state;
  Client ha(broker.url());
  ha.subscribe("homeassistant/#");
  json m = base_mqtt(broker);
  m["commands_enabled"] = true;
  Rig rig(m, state.path);
  const std::string p = "homeassistant/";
  const json device = {{"identifiers", {"hydroctl_t1"}}, {"name", "hydroctl t1"},
                       {"model", "hydroctl NFT controller"}, {"manufacturer", "hydroctl"},
                       {"sw_version", HYDRO_VERSION}};
  json origin = {{"name", "hydroctl"}, {"sw_version", HYDRO_VERSION}};
  if (!std::string_view(HYDRO_SUPPORT_URL).empty()) origin["support_url"] = HYDRO_SUPPORT_URL;
  auto common = [&](const json& c, const std::string& object) {
    EXPECT_EQ(c["unique_id"], "hydroctl_t1_" + object);
    // <component>.<object_id>, the form HA 2025.10+ reads instead of object_id.
    EXPECT_EQ(c["object_id"], "hydroctl_t1_" + object);
    EXPECT_TRUE(c["default_entity_id"].get<std::string>().ends_with(".hydroctl_t1_" + object)) << c;
    EXPECT_EQ(c["o"], origin);
    EXPECT_EQ(c["availability_topic"], "hydroctl/t1/availability");
    EXPECT_EQ(c["payload_available"], "online");
    EXPECT_EQ(c["payload_not_available"], "offline");
    EXPECT_EQ(c["device"], device);
  };
  json ph = wait_json(ha, p + "sensor/hydroctl_t1/ph/config");
  common(ph, "ph");
  EXPECT_EQ(ph["default_entity_id"], "sensor.hydroctl_t1_ph");
  EXPECT_EQ(ph["device_class"], "ph");
  EXPECT_EQ(ph["state_class"], "measurement");
  EXPECT_EQ(ph["state_topic"], "hydroctl/t1/state");
  EXPECT_EQ(ph["value_template"], "{{ value_json.ph }}");
  EXPECT_FALSE(ph.contains("unit_of_measurement"));

  json tds = wait_json(ha, p + "sensor/hydroctl_t1/tds/config");
  common(tds, "tds");
  EXPECT_EQ(tds["unit_of_measurement"], "ppm");
  EXPECT_FALSE(tds.contains("device_class"));
  EXPECT_EQ(tds["state_class"], "measurement");
  EXPECT_EQ(tds["value_template"], "{{ value_json.tds_ppm }}");

  // The TDS channel again as EC, in HA's conductivity class (µS/cm).
  json ec = wait_json(ha, p + "sensor/hydroctl_t1/ec/config");
  common(ec, "ec");
  EXPECT_EQ(ec["device_class"], "conductivity");
  EXPECT_EQ(ec["unit_of_measurement"], "µS/cm");
  EXPECT_EQ(ec["state_class"], "measurement");
  json probe = wait_json(ha, p + "binary_sensor/hydroctl_t1/ph_probe/config");
  common(probe, "ph_probe");
  EXPECT_EQ(probe["device_class"], "problem");
  EXPECT_NE(probe["value_template"].get<std::string>().find("probe_suspect"), std::string::npos);

  json temp = wait_json(ha, p + "sensor/hydroctl_t1/temperature/config");
  common(temp, "temperature");
  EXPECT_EQ(temp["device_class"], "temperature");
  EXPECT_EQ(temp["unit_of_measurement"], "°C");

  json vol = wait_json(ha, p + "sensor/hydroctl_t1/volume/config");
  common(vol, "volume");
  EXPECT_EQ(vol["device_class"], "volume_storage");
  EXPECT_EQ(vol["unit_of_measurement"], "L");
  EXPECT_EQ(vol["suggested_display_precision"], 1);
  EXPECT_EQ(vol["value_template"], "{{ value_json.volume_l }}");

  for (const std::string pump : {"ph_up", "ph_down", "ab_mix"}) {
    json ms = wait_json(ha, p + "sensor/hydroctl_t1/today_" + pump + "_ms/config");
    common(ms, "today_" + pump + "_ms");
    EXPECT_EQ(ms["unit_of_measurement"], "ms");
    EXPECT_EQ(ms["value_template"], "{{ value_json.today." + pump + ".ms }}");
    json ml = wait_json(ha, p + "sensor/hydroctl_t1/today_" + pump + "_ml/config");
    EXPECT_EQ(ml["unit_of_measurement"], "mL");
    EXPECT_EQ(ml["state_class"], "total_increasing");
    json btn = wait_json(ha, p + "button/hydroctl_t1/dose_" + pump + "/config");
    common(btn, "dose_" + pump);
    EXPECT_EQ(btn["command_topic"], "hydroctl/t1/cmd/ha_dose/" + pump);
  }
  json cycle = wait_json(ha, p + "sensor/hydroctl_t1/cycle_state/config");
  EXPECT_EQ(cycle["value_template"], "{{ value_json.cycle.state }}");

  json alarm = wait_json(ha, p + "binary_sensor/hydroctl_t1/alarm_active/config");
  common(alarm, "alarm_active");
  EXPECT_EQ(alarm["default_entity_id"], "binary_sensor.hydroctl_t1_alarm_active");
  EXPECT_EQ(alarm["device_class"], "problem");
  json link = wait_json(ha, p + "binary_sensor/hydroctl_t1/link_up/config");
  EXPECT_EQ(link["device_class"], "connectivity");

  // Pause is a switch with the paused state; its payloads are commands.
  json pause = wait_json(ha, p + "switch/hydroctl_t1/pause/config");
  common(pause, "pause");
  EXPECT_EQ(pause["command_topic"], "hydroctl/t1/cmd");
  EXPECT_EQ(json::parse(pause["payload_on"].get<std::string>()),
            (json{{"id", "ha-pause"}, {"cmd", "pause"}}));
  EXPECT_EQ(json::parse(pause["payload_off"].get<std::string>()),
            (json{{"id", "ha-resume"}, {"cmd", "resume"}}));
  EXPECT_EQ(pause["state_topic"], "hydroctl/t1/state");
  EXPECT_EQ(pause["value_template"], "{{ 'ON' if value_json.paused else 'OFF' }}");
  json ack = wait_json(ha, p + "button/hydroctl_t1/ack_alarms/config");
  EXPECT_EQ(ack["command_topic"], "hydroctl/t1/cmd/ha_ack");
  json band = wait_json(ha, p + "number/hydroctl_t1/band_ph_min/config");
  EXPECT_EQ(band["device_class"], "ph");
  EXPECT_EQ(band["min"], 0.0);
  EXPECT_EQ(band["max"], 14.0);
  json select = wait_json(ha, p + "select/hydroctl_t1/crop_profile/config");
  EXPECT_EQ(select["options"].front(), "no profile");
  EXPECT_NE(std::find(select["options"].begin(), select["options"].end(), "kale/all"),
            select["options"].end());

  json num = wait_json(ha, p + "number/hydroctl_t1/dose_amount/config");
  common(num, "dose_amount");
  EXPECT_EQ(num["command_topic"], "hydroctl/t1/cmd/ha_dose_amount");
  EXPECT_EQ(num["state_topic"], "hydroctl/t1/ha_dose_amount");
  EXPECT_EQ(num["unit_of_measurement"], "ms");
  EXPECT_EQ(num["min"], 1.0);
  EXPECT_EQ(num["max"], 60000.0);

  // Home Assistant restarts: everything is sent again.
  ha.drain("homeassistant/sensor/hydroctl_t1/ph/config", 500ms);
  ha.publish("homeassistant/status", "online");
  json again = wait_json(ha, p + "sensor/hydroctl_t1/ph/config");
  EXPECT_EQ(again, ph);
  EXPECT_EQ(wait_json(ha, p + "number/hydroctl_t1/dose_amount/config"), num);
}

TEST(TelemetryMqtt, CommandEntitiesAreRemovedWhenCommandsAreDisabled) {
  Broker broker;
  TempDir state;
  Client ha(broker.url());
  ha.subscribe("homeassistant/button/#");
  Rig rig(base_mqtt(broker), state.path);
  auto m = ha.wait("homeassistant/button/hydroctl_t1/ack_alarms/config");
  ASSERT_TRUE(m);
  EXPECT_EQ((*m)->to_string(), "");
}

struct CommandCase {
  std::string name;
  std::string payload;
  std::string code;     // "" = ok
  std::string message;  // part of the error
};

// Commands enabled, and a client that watches the replies and availability.
struct MqttCommands : ::testing::Test {
  MqttCommands() {
    m["commands_enabled"] = true;
    cli.subscribe("hydroctl/t1/cmd/result");
    cli.subscribe("hydroctl/t1/availability");
  }
  Broker broker;
  TempDir state;
  Handler handler;
  json m = base_mqtt(broker);
  Client cli{broker.url()};
};

TEST_F(MqttCommands, AreValidatedAndAnswered) {
  Rig rig(m, state.path, handler.fn());
  ASSERT_TRUE(cli.wait("hydroctl/t1/availability"));

  const std::vector<CommandCase> cases = {
      {"valid dose", R"({"id":1,"cmd":"dose","pump":"ph_up","ms":500})", "", ""},
      {"malformed", R"({"id":2,"cmd":"dose",)", "bad_request", "not valid JSON"},
      {"wrong type", R"({"id":3,"cmd":"dose","pump":"ph_up","ms":"500"})", "bad_request", "ms: must be an integer"},
      {"out of range", R"({"id":4,"cmd":"dose","pump":"ph_up","ms":999999})", "bad_request", "within [1, 60000]"},
      {"oversized", R"({"id":5,"cmd":"pause","x":")" + std::string(1500, 'a') + "\"}", "bad_request", "limit is 1024"},
      {"unknown", R"({"id":6,"cmd":"self_destruct"})", "unknown_command", "self_destruct"},
      {"not object", R"("pause")", "bad_request", "must be a JSON object"},
      {"valid pause", R"({"id":"p","cmd":"pause"})", "", ""},
  };
  std::size_t expected_calls = 0;
  for (const auto& c : cases) {
    cli.publish("hydroctl/t1/cmd", c.payload);
    const json r = wait_json(cli, "hydroctl/t1/cmd/result");
    if (c.code.empty()) {
      ++expected_calls;
      EXPECT_TRUE(r["ok"].get<bool>()) << c.name << ": " << r;
    } else {
      EXPECT_FALSE(r["ok"].get<bool>()) << c.name;
      EXPECT_EQ(r["error"]["code"], c.code) << c.name;
      EXPECT_NE(r["error"]["message"].get<std::string>().find(c.message), std::string::npos)
          << c.name << ": " << r;
    }
    EXPECT_EQ(handler.count(), expected_calls) << c.name;
  }
  ASSERT_EQ(handler.count(), 2u);
  EXPECT_EQ(handler.calls[0], (json{{"id", 1}, {"cmd", "dose"}, {"pump", "ph_up"}, {"ms", 500}}));
  EXPECT_EQ(handler.calls[1], (json{{"id", "p"}, {"cmd", "pause"}}));
  // Replies carry the request id when there is one.
  cli.publish("hydroctl/t1/cmd", R"({"id":"z","cmd":"dose","pump":"acid","ms":5})");
  EXPECT_EQ(wait_json(cli, "hydroctl/t1/cmd/result")["id"], "z");

  // Home Assistant: set the amount on the number entity, press the button.
  cli.publish("hydroctl/t1/cmd/ha_dose_amount", "750");
  EXPECT_TRUE(wait_json(cli, "hydroctl/t1/cmd/result")["ok"].get<bool>());
  cli.publish("hydroctl/t1/cmd/ha_dose_amount", "1e9");
  EXPECT_FALSE(wait_json(cli, "hydroctl/t1/cmd/result")["ok"].get<bool>());
  cli.publish("hydroctl/t1/cmd/ha_dose/ph_down", "PRESS");
  EXPECT_TRUE(wait_json(cli, "hydroctl/t1/cmd/result")["ok"].get<bool>());
  ASSERT_EQ(handler.count(), 3u);
  EXPECT_EQ(handler.calls[2],
            (json{{"id", "ha-dose-ph_down"}, {"cmd", "dose"}, {"pump", "ph_down"}, {"ms", 750}}));
  cli.publish("hydroctl/t1/cmd/ha_dose/water", "PRESS");
  EXPECT_EQ(wait_json(cli, "hydroctl/t1/cmd/result")["error"]["code"], "bad_request");
  EXPECT_EQ(handler.count(), 3u);
  const json h = rig.health()["commands"];
  EXPECT_EQ(h["accepted"], 3);
  EXPECT_EQ(h["rejected"], 8);
}

TEST(TelemetryMqtt, CommandsWhileDisabledAreRefused) {
  Broker broker;
  TempDir state;
  Handler handler;
  Client cli(broker.url());
  cli.subscribe("hydroctl/t1/cmd/result");
  cli.subscribe("hydroctl/t1/availability");
  Rig rig(base_mqtt(broker), state.path, handler.fn());
  ASSERT_TRUE(cli.wait("hydroctl/t1/availability"));
  for (const std::string payload : {R"({"id":1,"cmd":"pause"})", R"({"id":2,"cmd":"dose","pump":"ph_up","ms":500})"}) {
    cli.publish("hydroctl/t1/cmd", payload);
    const json r = wait_json(cli, "hydroctl/t1/cmd/result");
    EXPECT_FALSE(r["ok"].get<bool>());
    EXPECT_EQ(r["error"]["code"], "refused");
    EXPECT_NE(r["error"]["message"].get<std::string>().find("commands_enabled"), std::string::npos);
  }
  cli.publish("hydroctl/t1/cmd/ha_dose/ph_up", "PRESS");
  EXPECT_EQ(wait_json(cli, "hydroctl/t1/cmd/result")["error"]["code"], "refused");
  EXPECT_EQ(handler.count(), 0u);
}

// A command runs at most once and only when meant (issue 11, finding 4).
TEST_F(MqttCommands, RetainedOnesAreNeverExecuted) {
  // Left on the broker before hydrod starts, as after a restart.
  cli.publish("hydroctl/t1/cmd", R"({"id":"r","cmd":"dose","pump":"ab_mix","ms":500})", 1, true);
  cli.publish("hydroctl/t1/cmd/ha_dose/ph_up", "PRESS", 1, true);
  for (int restart = 0; restart < 2; ++restart) {
    SCOPED_TRACE(restart);
    Rig rig(m, state.path, handler.fn());
    std::set<std::string> ids;
    for (int i = 0; i < 2; ++i) {
      const json r = wait_json(cli, "hydroctl/t1/cmd/result");
      EXPECT_EQ(r["error"]["code"], "refused") << r;
      EXPECT_NE(r["error"]["message"].get<std::string>().find("retained command not executed"),
                std::string::npos)
          << r;
      ids.insert(r["id"].get<std::string>());
    }
    EXPECT_EQ(ids, (std::set<std::string>{"r", "ha-dose-ph_up"}));
    // A live command on the same topic still runs.
    cli.publish("hydroctl/t1/cmd", R"({"id":"live","cmd":"pause"})");
    EXPECT_TRUE(wait_json(cli, "hydroctl/t1/cmd/result")["ok"].get<bool>());
  }
  ASSERT_EQ(handler.count(), 2u);
  EXPECT_EQ(handler.calls[0]["cmd"], "pause");
  EXPECT_EQ(handler.calls[1]["cmd"], "pause");
}

TEST_F(MqttCommands, OneSentWhileHydrodIsOfflineDoesNotRunLater) {
  {
    Rig rig(m, state.path, handler.fn());
    ASSERT_TRUE(cli.wait("hydroctl/t1/availability"));
  }
  // hydrod is gone, its persistent session stays on the broker. Before the
  // fix the broker queued this QoS 1 dose and hydrod ran it on reconnect.
  cli.publish("hydroctl/t1/cmd", R"({"id":"late","cmd":"dose","pump":"ab_mix","ms":500})");
  std::this_thread::sleep_for(500ms);
  Rig rig(m, state.path, handler.fn());
  ASSERT_TRUE(cli.wait("hydroctl/t1/availability"));
  EXPECT_TRUE(cli.drain("hydroctl/t1/cmd/result", 3s).empty());
  EXPECT_EQ(handler.count(), 0u);
}

TEST_F(MqttCommands, StampedTooLongAgoAreRefused) {
  m["max_command_age_s"] = 10;
  Rig rig(m, state.path, handler.fn());
  ASSERT_TRUE(cli.wait("hydroctl/t1/availability"));
  const double now =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  for (const double age : {29.0, -60.0}) {
    cli.publish("hydroctl/t1/cmd", json{{"id", "old"}, {"cmd", "dose"}, {"pump", "ph_up"},
                                        {"ms", 500}, {"ts", now - age}}.dump());
    const json r = wait_json(cli, "hydroctl/t1/cmd/result");
    EXPECT_EQ(r["error"]["code"], "refused") << r;
    EXPECT_NE(r["error"]["message"].get<std::string>().find("mqtt.max_command_age_s (10 s)"),
              std::string::npos)
        << r;
  }
  cli.publish("hydroctl/t1/cmd", json{{"id", "fresh"}, {"cmd", "pause"}, {"ts", now}}.dump());
  EXPECT_TRUE(wait_json(cli, "hydroctl/t1/cmd/result")["ok"].get<bool>());
  ASSERT_EQ(handler.count(), 1u);
  EXPECT_EQ(handler.calls[0], (json{{"id", "fresh"}, {"cmd", "pause"}}));  // ts is not passed on
}

// Issue 20, item 1: one payload aborted hydrod (nlohmann type_error 316 on
// the reply, then on every state publish). The exact repros of the issue: a
// lone 0xff, and a pump name whose error cut "<31 x a>€" inside the euro sign.
TEST_F(MqttCommands, HostileUtf8GetsANamedErrorAndTheStateIsStillPublished) {
  Rig rig(m, state.path, handler.fn());
  ASSERT_TRUE(cli.wait("hydroctl/t1/availability"));
  cli.subscribe("hydroctl/t1/state");
  const struct {
    std::string payload, code, message;
  } cases[] = {
      {"\xff", "bad_request",
       "payload is not valid JSON: line 1, column 1: syntax error while "
       "parsing value - invalid literal; last read: '\\xff'"},
      {R"({"cmd":"dose","pump":")" + std::string(31, 'a') + "\xe2\x82\xac" + R"(","ms":100})",
       "bad_request",
       "pump: must be one of ph_up, ph_down, ab_mix, got \"" + std::string(31, 'a') + "...\""},
      {"{\"cmd\":\"\xc3\"}", "bad_request", "ill-formed UTF-8 byte"},
      {"{\"id\":\"a\xed\xa0\x80\",\"cmd\":\"pause\"}", "bad_request", "ill-formed UTF-8 byte"},
      {std::string("{\"cmd\":\"pause\"}\0\n", 17), "bad_request", "column 16: NUL byte"},
  };
  for (const auto& c : cases) {
    cli.publish("hydroctl/t1/cmd", c.payload);
    const auto msg = cli.wait("hydroctl/t1/cmd/result");
    ASSERT_TRUE(msg) << "no reply to " << c.payload;
    const json r = json::parse((*msg)->to_string());  // strict: valid UTF-8
    EXPECT_EQ(r["error"]["code"], c.code) << r;
    EXPECT_NE(r["error"]["message"].get<std::string>().find(c.message), std::string::npos) << r;
  }
  EXPECT_EQ(handler.count(), 0u);
  // The state carries the telemetry's health, as hydrod's does: the last
  // error went in there and must serialise too.
  rig.io.run([&] {
    json s = sample_state();
    s["telemetry"] = rig.tel->health();
    rig.tel->publish_state(s);
  });
  const json st = wait_json(cli, "hydroctl/t1/state");
  EXPECT_EQ(st["telemetry"]["commands"]["rejected"], std::size(cases));
  EXPECT_TRUE(rig.connected());
}

// Issue 20, item 8: QoS 1 delivers at least once, and a sender retries; the
// same id doses once, and the repeat is answered with the first reply.
TEST_F(MqttCommands, TheSameIdRunsOnce) {
  Rig rig(m, state.path, handler.fn());
  ASSERT_TRUE(cli.wait("hydroctl/t1/availability"));
  const std::string dose = R"({"id":"d-1","cmd":"dose","pump":"ph_up","ms":500})";
  cli.publish("hydroctl/t1/cmd", dose);
  const json first = wait_json(cli, "hydroctl/t1/cmd/result");
  EXPECT_TRUE(first["ok"].get<bool>()) << first;
  cli.publish("hydroctl/t1/cmd", dose);
  const json again = wait_json(cli, "hydroctl/t1/cmd/result");
  EXPECT_EQ(again["ok"], false) << again;
  EXPECT_EQ(again["id"], "d-1");
  EXPECT_EQ(again["error"]["code"], "duplicate") << again;
  EXPECT_NE(again["error"]["message"].get<std::string>().find("already ran"), std::string::npos);
  EXPECT_EQ(again["original"], first);
  EXPECT_EQ(handler.count(), 1u);
  // An integer id, and another id, run; a request that was not understood
  // leaves its id free for the corrected one.
  cli.publish("hydroctl/t1/cmd", R"({"id":7,"cmd":"pause"})");
  EXPECT_TRUE(wait_json(cli, "hydroctl/t1/cmd/result")["ok"].get<bool>());
  cli.publish("hydroctl/t1/cmd", R"({"id":"7","cmd":"pause"})");
  EXPECT_TRUE(wait_json(cli, "hydroctl/t1/cmd/result")["ok"].get<bool>());
  cli.publish("hydroctl/t1/cmd", R"({"id":7,"cmd":"pause"})");
  EXPECT_EQ(wait_json(cli, "hydroctl/t1/cmd/result")["error"]["code"], "duplicate");
  cli.publish("hydroctl/t1/cmd", R"({"id":"d-2","cmd":"dose","pump":"ph_up","ms":"500"})");
  EXPECT_EQ(wait_json(cli, "hydroctl/t1/cmd/result")["error"]["code"], "bad_request");
  cli.publish("hydroctl/t1/cmd", R"({"id":"d-2","cmd":"dose","pump":"ph_up","ms":500})");
  EXPECT_TRUE(wait_json(cli, "hydroctl/t1/cmd/result")["ok"].get<bool>());
  // Home Assistant's pause button sends the same payload at every press.
  for (int press = 0; press < 2; ++press) {
    cli.publish("hydroctl/t1/cmd", R"({"id":"ha-pause","cmd":"pause"})");
    EXPECT_TRUE(wait_json(cli, "hydroctl/t1/cmd/result")["ok"].get<bool>()) << press;
  }
  EXPECT_EQ(handler.count(), 6u);
  EXPECT_EQ(rig.health()["commands"]["rejected"], 3);
}

// ---- TLS and authentication ----

struct TlsRig {
  TempDir dir;
  Certs certs{dir.path};
  Broker broker{{true, &certs, {{"hydro", "right-password"}, {"watcher", "w"}}}};
  json mqtt(const std::string& password, const fs::path& ca) {
    write_file(dir.path / "pw", password + "\n");
    return {{"enabled", true}, {"url", broker.url()}, {"device_id", "t1"},
            {"username", "hydro"}, {"password_file", (dir.path / "pw").string()},
            {"tls", {{"ca_file", ca.string()}}}, {"reconnect_min_s", 1}, {"reconnect_max_s", 2}};
  }
};

TEST(TelemetryTls, SelfSignedCaAndPasswordWork) {
  TlsRig t;
  Client sub(t.broker.url(), {"", "watcher", "w", t.certs.ca.string()});
  sub.subscribe("hydroctl/t1/#");
  TempDir state;
  Rig rig(t.mqtt("right-password", t.certs.ca), state.path);
  ASSERT_TRUE(sub.wait("hydroctl/t1/availability")) << t.broker.log();
  rig.io.run([&] { rig.tel->publish_event(event(1)); });
  auto ev = sub.wait("hydroctl/t1/event");
  ASSERT_TRUE(ev);
  EXPECT_EQ(json::parse((*ev)->to_string())["seq"], 1);
  EXPECT_TRUE(rig.connected());
}

TEST(TelemetryTls, WrongPasswordIsAClearErrorAndTheLoopRuns) {
  TlsRig t;
  TempDir state;
  Rig rig(t.mqtt("wrong-password", t.certs.ca), state.path);
  json h;
  ASSERT_TRUE(eventually([&] {
    h = rig.health()["mqtt"];
    return h["last_error"].is_string();
  })) << h;
  EXPECT_FALSE(h["connected"].get<bool>());
  EXPECT_NE(h["last_error"].get<std::string>().find("check user name and password"), std::string::npos) << h;
  EXPECT_EQ(h.dump().find("wrong-password"), std::string::npos) << "secret in health()";
  // The loop keeps serving: events are accepted (buffered) and timers run.
  rig.io.run([&] { rig.tel->publish_event(event(1)); });
  EXPECT_EQ(rig.health()["mqtt"]["buffered"], 1);
}

TEST(TelemetryTls, UntrustedCertificateIsAClearError) {
  TlsRig t;
  TempDir state;
  Rig rig(t.mqtt("right-password", t.certs.other_ca), state.path);
  json h;
  ASSERT_TRUE(eventually([&] {
    h = rig.health()["mqtt"];
    return h["last_error"].is_string();
  })) << h;
  EXPECT_FALSE(h["connected"].get<bool>());
  const std::string e = h["last_error"].get<std::string>();
  EXPECT_NE(e.find("TLS handshake failed"), std::string::npos) << e;
}

}  // namespace
}  // namespace hydro::telemetry::test
