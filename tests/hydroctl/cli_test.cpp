// hydroctl against a real Unix socket served by a thread speaking
// docs/socket.md: command lines, the requests they send, what they print,
// and their exit codes.
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstring>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>

#include <utility>  // Boost 1.74 Asio in C++20 needs it first

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/post.hpp>

#include "hydro/app/control_server.hpp"
#include "hydro/app/requests.hpp"
#include "hydro/fis/fis.hpp"
#include "test_server.hpp"

namespace hydro::cli::test {
namespace {

const json kState = json::parse(R"({
  "time": "2024-05-01T12:00:00.250Z",
  "ph": 5.92, "tds_ppm": 812.0, "temperature_c": 24.8, "volume_l": null,
  "readings_age_s": 1.2,
  "pumps": {"ph_up": {"on": false, "remaining_ms": 0}, "ph_down": {"on": false, "remaining_ms": 0},
            "ab_mix": {"on": true, "remaining_ms": 1400}, "water": {"on": false, "remaining_ms": 0}},
  "cycle": {"state": "mixing", "next_step_in_s": 42.0},
  "paused": true,
  "today": {"ph_up": {"ms": 1200, "ml": 2.4}, "ph_down": {"ms": 0, "ml": 0.0},
            "ab_mix": {"ms": 5300, "ml": 10.6}, "water": {"ms": 0, "ml": 0.0}},
  "alarms": [{"id": 12, "code": "sonar_fault", "message": "no echo for 60 s",
              "raised_at": "2024-05-01T11:58:10.000Z", "acked": false}],
  "alarm_active": true,
  "bottles": {"ph_up": {"size_ml": 1000, "remaining_ml": 612.4, "days_left": 7.7, "use_ml_per_day": 79.5, "low_ml": 200},
              "ph_down": {"size_ml": null, "remaining_ml": null, "days_left": null, "use_ml_per_day": 0, "low_ml": null},
              "ab_mix": {"size_ml": 500, "remaining_ml": 480, "days_left": null, "use_ml_per_day": 0, "low_ml": 100}},
  "adaptive": {"enabled": true,
    "response": {"ph_up": {"doses": 2, "ph_per_ms": 0.00152, "uncertainty_pct": 9, "at": 5.92, "volume_l": 19.6},
                 "ph_down": {"doses": 0, "ph_per_ms": 0.0016, "uncertainty_pct": 41, "at": 5.92, "volume_l": 19.6},
                 "ab_mix": {"doses": 1, "ppm_per_ms": 0.24, "uncertainty_pct": 10, "at": 812, "volume_l": 19.6}},
    "last_dose": {"pump": "ph_up", "fis_ms": 689, "sent_ms": 646, "from": 4.98, "predicted": 6.0,
                  "low": 5.82, "high": 6.17, "target": 6.0, "far_edge_limited": false,
                  "learned_doses": 1, "at": "2024-05-01T11:57:00.000Z"}},
  "link": {"up": true, "port": "/dev/ttyACM0", "crc_errors": 3, "naks": 1, "retransmits": 4,
           "timeouts": 0, "reconnects": 2}
})");

// Answers like hydrod would for a well-behaved session.
std::optional<std::string> daemon_like(const json& req) {
  const std::string cmd = req.value("cmd", "");
  if (cmd == "status") return ok_reply(req, kState);
  if (cmd == "dose") {
    if (req.value("pump", "") == "ph_down") {
      return error_reply(req, "refused", "ph_down: daily cap 20.0 ml reached (19.6 ml dosed today)");
    }
    const int ms = req.contains("ms") ? req["ms"].get<int>() : 2500;
    return ok_reply(req, {{"dose_id", 42}, {"pump", req["pump"]}, {"pulse_ms", ms},
                          {"volume_ml", ms / 500.0}});
  }
  if (cmd == "pause") return ok_reply(req, {{"paused", true}});
  if (cmd == "resume") return ok_reply(req, {{"paused", false}});
  if (cmd == "alarms") return ok_reply(req, {{"alarms", kState["alarms"]}});
  if (cmd == "ack") return ok_reply(req, {{"alarm_id", req["alarm_id"]}, {"acked", true}});
  if (cmd == "calibrate") {
    return ok_reply(req, {{"sensor", req["sensor"]},
                          {"raw", {{"adc", 512}, {"volts", 2.5}}},
                          {"pending", json::array({{{"value", 7.0}, {"adc", 512}, {"volts", 2.5}}})},
                          {"active", {{"source", "config"}, {"points", json::array()}}}});
  }
  if (cmd == "tune_reset") {
    json pumps = req.contains("pump") ? json::array({req["pump"]})
                                      : json::array({"ph_up", "ph_down", "ab_mix"});
    return ok_reply(req, {{"reset", pumps}, {"reason", req.value("reason", "operator") == "refill"
                                                          ? "tank refilled"
                                                          : "operator request"}});
  }
  if (cmd == "alerts") {
    return ok_reply(req, {{"channels", json::array({{{"name", "phone"}, {"type", "ntfy"},
                                                     {"last_success_ms", nullptr},
                                                     {"last_error", "HTTP 401"},
                                                     {"last_error_ms", 1714564800000},
                                                     {"queued", 2}, {"sent", 0}, {"dropped", 0},
                                                     {"rejected", true}}})},
                          {"held", 0},
                          {"recent", json::array({{{"channel", "phone"}, {"key", "a7.raised"},
                                                   {"kind", "raised"}, {"state", "queued"},
                                                   {"title", "rack1: sensor_ph (critical)"},
                                                   {"attempts", 1}, {"created_ms", 1714564800000},
                                                   {"next_try_ms", 1714565100000},
                                                   {"last_error", "HTTP 401"}}})},
                          {"queued", json::array()},
                          {"last_test", nullptr}});
  }
  if (cmd == "alerts_test") {
    json channels = json::array({{{"name", "hook"}, {"type", "webhook"}, {"outcome", "accepted"},
                                  {"detail", "HTTP 200"}, {"elapsed_ms", 12}}});
    if (!req.contains("channel"))
      channels.push_back({{"name", "phone"}, {"type", "ntfy"}, {"outcome", "rejected"},
                          {"detail", "HTTP 401"}, {"elapsed_ms", 9}});
    return ok_reply(req, {{"channels", channels}, {"all_accepted", req.contains("channel")},
                          {"at_ms", 1714564800000}});
  }
  if (cmd == "bottle") {
    const json b = {{"size_ml", req.value("ml", 500.0)}, {"remaining_ml", req.value("ml", 500.0)},
                    {"days_left", 6.25}, {"use_ml_per_day", 80.0}, {"low_ml", 100.0}};
    if (req["action"] == "list")
      return ok_reply(req, {{"bottles", {{"ph_up", b},
                                         {"ph_down", {{"size_ml", nullptr}, {"remaining_ml", nullptr},
                                                      {"days_left", nullptr}, {"use_ml_per_day", 12.5},
                                                      {"low_ml", nullptr}}}}}});
    return ok_reply(req, {{"pump", req["pump"]}, {"bottle", b}});
  }
  if (cmd == "reload") {
    return error_reply(req, "refused", "config file is invalid; keeping the running one",
                       json::array({"control.ph_min: must be below ph_max", "dosing.x: unknown key"}));
  }
  return error_reply(req, "unknown_command", "unknown command " + cmd);
}

struct Fixture : ::testing::Test {
  TempDir dir;
  TestServer server{dir.file("hydrod.sock"), daemon_like};
  CliResult cli(const std::vector<std::string>& args) { return run_cli(args, server.path()); }
  json last_request() { return server.requests().back(); }
};

TEST_F(Fixture, CommandsSendTheDocumentedRequests) {
  struct Case {
    std::vector<std::string> args;
    const char* request;  // the request without "id"
    const char* out;      // substring of stdout
  };
  const Case cases[] = {
      {{"dose", "ph_up", "500ms"}, R"({"cmd":"dose","pump":"ph_up","ms":500})",
       "dose 42: ph_up 500 ms (1.00 ml) queued"},
      {{"dose", "water", "1.5s"}, R"({"cmd":"dose","pump":"water","ms":1500})", "1500 ms"},
      {{"dose", "ab_mix", "5ml"}, R"({"cmd":"dose","pump":"ab_mix","ml":5.0})", "queued"},
      {{"pause"}, R"({"cmd":"pause"})", "paused: automatic dosing and filling stopped"},
      {{"resume"}, R"({"cmd":"resume"})", "resumed"},
      {{"alarms", "ack", "12"}, R"({"cmd":"ack","alarm_id":12})", "alarm 12 acknowledged"},
      {{"alarms"}, R"({"cmd":"alarms"})", "sonar_fault"},
      {{"calibrate", "ph", "--point", "7.0"},
       R"({"cmd":"calibrate","sensor":"ph","action":"point","value":7.0})",
       "next: a second buffer"},
      {{"calibrate", "tds", "--save"}, R"({"cmd":"calibrate","sensor":"tds","action":"save"})",
       "live adc 512"},
      {{"calibrate", "ph"}, R"({"cmd":"calibrate","sensor":"ph","action":"show"})", "in force (config)"},
      {{"tune", "reset"}, R"({"cmd":"tune_reset"})", "reset (operator request): ph_up, ph_down, ab_mix"},
      {{"alerts"}, R"({"cmd":"alerts"})", "REJECTED"},
      {{"alerts", "test", "hook"}, R"({"cmd":"alerts_test","channel":"hook"})",
       "hook          webhook  ok (accepted: HTTP 200, 12 ms)"},
      {{"tune", "reset", "--refill"}, R"({"cmd":"tune_reset","reason":"refill"})", "tank refilled"},
      {{"tune", "reset", "ph_down", "--bottle"},
       R"({"cmd":"tune_reset","pump":"ph_down","reason":"bottle_swap"})", "ph_down"},
      {{"bottle"}, R"({"cmd":"bottle","action":"list"})", "ph_up    500 of 500 mL left, 6.2 days, uses 80.0 mL/day"},
      {{"bottle", "list"}, R"({"cmd":"bottle","action":"list"})", "ph_down  size not stated ('hydroctl bottle set ph_down ML'), uses 12.5 mL/day"},
      {{"bottle", "set", "ph_up", "750"}, R"({"cmd":"bottle","action":"set","pump":"ph_up","ml":750.0})",
       "ph_up bottle set to 750 mL"},
      {{"bottle", "refill", "ab_mix"}, R"({"cmd":"bottle","action":"refill","pump":"ab_mix"})",
       "ab_mix bottle refilled to 500 mL"},
      {{"history", "--since", "2h", "--kinds", "doses,alarms", "--limit", "5", "--json"},
       R"({"cmd":"history","since_s":1714557600.0,"until_s":1714564800.0,"kinds":["doses","alarms"],"limit":5})",
       ""},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(testing::PrintToString(c.args));
    const auto r = cli(c.args);
    json req = last_request();
    EXPECT_TRUE(req["id"].is_number_integer());
    req.erase("id");
    if (c.args[0] != "history") {
      EXPECT_EQ(r.code, kOk) << r.err;
      EXPECT_NE(r.out.find(c.out), std::string::npos) << r.out;
    }
    EXPECT_EQ(req, json::parse(c.request));
  }
}

// Issue 25: every command with output takes --json and prints the daemon's
// result as is.
TEST_F(Fixture, DosePauseResumeAndReloadTakeJson) {
  const auto dose = cli({"dose", "ph_up", "300ms", "--json"});
  ASSERT_EQ(dose.code, kOk) << dose.err;
  EXPECT_EQ(json::parse(dose.out)["pulse_ms"], 300);
  for (const char* cmd : {"pause", "resume"}) {
    const auto r = cli({cmd, "--json"});
    ASSERT_EQ(r.code, kOk) << r.err;
    EXPECT_EQ(json::parse(r.out)["paused"], std::string(cmd) == "pause");
  }
  // A refusal is still exit 1 with hydrod's reason.
  const auto reload = cli({"reload", "--json"});
  EXPECT_EQ(reload.code, kFailed);
  EXPECT_NE(reload.err.find("control.ph_min"), std::string::npos) << reload.err;
}

TEST_F(Fixture, StatusIsReadable) {
  const auto r = cli({"status"});
  ASSERT_EQ(r.code, kOk) << r.err;
  for (const char* expected : {
           "hydrod 2024-05-01 12:00:00   PAUSED",
           "Readings (1.2 s ago)",
           "pH               5.92",
           "TDS               812 ppm",
           "24.8 \u00b0C",
           "volume              - (unknown or sensor fault)",
           "Cycle     mixing, next step in 42 s",
           "ab_mix ON (1.4 s left)",
           "ph_up 2.4 ml (1200 ms)",
           "Alarms    ACTIVE",
           "#12 sonar_fault: no echo for 60 s (raised 2024-05-01 11:58:10, not acknowledged)",
           "Link      up on /dev/ttyACM0",
           "crc_errors 3 naks 1 retransmits 4 timeouts 0 reconnects 2",
           "Bottles",
           "ph_up    612 of 1000 mL left, 7.7 days, uses 79.5 mL/day",
           "ph_down  size not stated",
           "ab_mix   480 of 500 mL left, days unknown, uses 0.0 mL/day",
           "Adaptive  on",
           "ph_up    0.00152 pH/ms +-9 % at pH 5.92, 19.6 L (2 doses learned)",
           "ab_mix   0.240 ppm/ms +-10 % at 812 ppm, 19.6 L (1 doses learned)",
           "last dose ph_up: FIS said 689 ms, model predicts pH 6.00 (5.82-6.17), sent 646 ms",
       }) {
    EXPECT_NE(r.out.find(expected), std::string::npos) << "missing: " << expected << "\n" << r.out;
  }
  const auto j = cli({"status", "--json"});
  ASSERT_EQ(j.code, kOk);
  EXPECT_EQ(json::parse(j.out), kState);
}

TEST_F(Fixture, WatchRefreshesAndStops) {
  const auto r = cli({"status", "--watch", "0.5", "--count", "3"});
  ASSERT_EQ(r.code, kOk) << r.err;
  EXPECT_EQ(r.sleeps, 2);
  EXPECT_EQ(server.requests().size(), 3u);
  std::size_t frames = 0;
  for (auto p = r.out.find("Cycle "); p != std::string::npos; p = r.out.find("Cycle ", p + 1)) ++frames;
  EXPECT_EQ(frames, 3u);
  EXPECT_EQ(r.out.find("\x1b[2J"), std::string::npos) << "no screen control when not a terminal";

  const auto dflt = cli({"status", "--watch", "--count", "1"});
  EXPECT_EQ(dflt.code, kOk) << dflt.err;
}

TEST_F(Fixture, RefusalsAreExitOneWithTheDaemonsReason) {
  auto r = cli({"dose", "ph_down", "2s"});
  EXPECT_EQ(r.code, kFailed);
  EXPECT_NE(r.err.find("hydrod refused: ph_down: daily cap 20.0 ml reached"), std::string::npos)
      << r.err;
  r = cli({"reload"});
  EXPECT_EQ(r.code, kFailed);
  EXPECT_NE(r.err.find("  control.ph_min: must be below ph_max\n  dosing.x: unknown key"),
            std::string::npos)
      << r.err;
}

TEST(CliTest, UsageErrorsAreExitTwoAndNameTheProblem) {
  struct Case {
    std::vector<std::string> args;
    int code;
    const char* text;  // substring of stderr (or stdout for exit 0)
  };
  const Case cases[] = {
      {{}, kUsage, "usage: hydroctl"},
      {{"--help"}, kOk, "exit codes:"},
      {{"help", "dose"}, kOk, "usage: hydroctl dose PUMP AMOUNT"},
      {{"frobnicate"}, kUsage, "unknown command 'frobnicate'"},
      {{"--sockett", "x", "status"}, kUsage, "unknown option '--sockett'"},
      {{"--socket"}, kUsage, "--socket: missing value"},
      {{"--timeout", "0", "status"}, kUsage, "--timeout must be in"},
      {{"status", "--jsno"}, kUsage, "unknown option '--jsno'"},
      {{"status", "extra"}, kUsage, "unexpected argument 'extra'"},
      {{"status", "--count", "2"}, kUsage, "--count needs --watch"},
      {{"status", "--watch", "0", "--count", "1"}, kUsage, "--watch SECONDS must be in"},
      {{"dose", "ph_up"}, kUsage, "AMOUNT is required"},
      {{"dose", "ph_sideways", "5ml"}, kUsage, "unknown pump 'ph_sideways'"},
      {{"dose", "ph_up", "5"}, kUsage, "AMOUNT needs a unit"},
      {{"dose", "ph_up", "-5ml"}, kUsage, "AMOUNT must be a positive number"},
      {{"dose", "ph_up", "20min"}, kUsage, "AMOUNT needs a unit"},
      {{"alarms", "ack"}, kUsage, "expected 'alarms ack ID'"},
      {{"alarms", "ack", "x"}, kUsage, "alarm ID must be a number"},
      {{"calibrate", "ec"}, kUsage, "sensor must be ph or tds"},
      {{"calibrate", "ph", "--point", "7", "--save"}, kUsage, "give one of"},
      {{"history", "--since", "yesterday"}, kUsage, "--since 'yesterday' is not a time"},
      {{"history", "--since", "1h", "--until", "2h"}, kUsage, "--since is after --until"},
      // Issue 20, item 10: each of these passed hydroctl (and 9999-12-31 was
      // then refused by hydrod, whose bound differed).
      {{"history", "--until", "9999-12-31"}, kUsage, "outside the history's range (1970-01-01T"},
      {{"history", "--since", "2024-02-30"}, kUsage, "2024-02-30 is not a date"},
      {{"history", "--since", "2024-05-01T10:00+25:00"}, kUsage, "UTC offset +25:00 is beyond"},
      {{"history", "--since", "0x10h"}, kUsage, "looks hexadecimal"},
      {{"history", "--csv", "--kinds", "readings,doses"}, kUsage, "--csv writes one kind"},
      {{"history", "--kinds", "dozes"}, kUsage, "unknown kind 'dozes'"},
      {{"history", "--csv", "--json"}, kUsage, "at most one of"},
      {{"config", "lint", "x"}, kUsage, "unknown config command 'lint'"},
      {{"config", "check"}, kUsage, "FILE is required"},
      {{"bottle", "set", "ph_up"}, kUsage, "needs the size in mL"},
      {{"bottle", "set", "water", "5"}, kUsage, "needs a PUMP (ph_up, ph_down or ab_mix), not 'water'"},
      {{"bottle", "refill", "ph_up", "5"}, kUsage, "'bottle refill' takes no ML"},
      {{"bottle", "drain"}, kUsage, "expected list, set or refill"},
      {{"bottle", "set", "ph_up", "lots"}, kUsage, "ML"},
      {{"tune"}, kUsage, "ACTION is required"},
      {{"tune", "forget"}, kUsage, "expected 'tune reset [PUMP]'"},
      {{"tune", "reset", "water"}, kUsage, "unknown pump 'water'"},
      {{"tune", "reset", "--bottle"}, kUsage, "--bottle needs the PUMP"},
      {{"tune", "reset", "ph_up", "--refill"}, kUsage, "--refill resets every pump"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(testing::PrintToString(c.args));
    const auto r = run_cli(c.args, "/nonexistent/hydrod.sock");
    EXPECT_EQ(r.code, c.code) << r.err;
    const std::string& text = c.code == kOk ? r.out : r.err;
    EXPECT_NE(text.find(c.text), std::string::npos) << text;
  }
}

// A channel that did not accept the test is a failure: exit 1, each
// channel's outcome printed.
TEST_F(Fixture, AlertsTestWithAFailedChannelIsExitOne) {
  const auto r = cli({"alerts", "test"});
  EXPECT_EQ(r.code, kFailed) << r.err;
  EXPECT_NE(r.out.find("phone         ntfy     FAILED (rejected: HTTP 401, 9 ms)"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("hook          webhook  ok"), std::string::npos) << r.out;
  EXPECT_EQ(cli({"alerts", "tset"}).code, kUsage);
}

TEST(CliTest, EveryCommandHasHelp) {
  for (const char* cmd : {"status", "history", "dose", "pause", "resume", "alarms", "calibrate",
                          "reload", "config", "ports", "tune", "flash", "alerts", "bottle"}) {
    SCOPED_TRACE(cmd);
    const auto r = run_cli({cmd, "--help"}, "/nonexistent/hydrod.sock");
    EXPECT_EQ(r.code, kOk) << r.err;
    EXPECT_EQ(r.out.rfind("usage: hydroctl ", 0), 0u) << r.out;
  }
}

TEST(CliTest, NoDaemonIsExitThree) {
  TempDir dir;
  for (const auto& args : std::vector<std::vector<std::string>>{
           {"status"}, {"pause"}, {"dose", "ph_up", "1s"}, {"history"}}) {
    SCOPED_TRACE(testing::PrintToString(args));
    const auto r = run_cli(args, dir.file("nobody-listens.sock"));
    EXPECT_EQ(r.code, kUnreachable);
    EXPECT_NE(r.err.find("cannot connect to hydrod at " + dir.file("nobody-listens.sock")),
              std::string::npos)
        << r.err;
    EXPECT_NE(r.err.find("is hydrod running?"), std::string::npos) << r.err;
  }
  // --watch keeps trying instead: the demo may start it before the daemon.
  const auto w = run_cli({"status", "--watch", "1", "--count", "2"}, dir.file("x.sock"));
  EXPECT_EQ(w.code, kOk);
  EXPECT_NE(w.out.find("retrying"), std::string::npos) << w.out;
}

// Issue 25: the crop table is built into hydroctl too, so listing it needs
// no daemon; what only hydrod knows (the active profile) says so.
TEST(CliTest, ProfileListAndShowWorkWithoutADaemon) {
  TempDir dir;
  const auto list = run_cli({"profile", "list"}, dir.file("nobody.sock"));
  EXPECT_EQ(list.code, kOk) << list.err;
  EXPECT_NE(list.out.find("lettuce"), std::string::npos) << list.out;
  EXPECT_NE(list.out.find("tomato"), std::string::npos) << list.out;
  EXPECT_NE(list.out.find("active: unknown (cannot connect to hydrod"), std::string::npos) << list.out;
  const auto show = run_cli({"profile", "show", "tomato", "--json"}, dir.file("nobody.sock"));
  ASSERT_EQ(show.code, kOk) << show.err;
  const auto j = nlohmann::json::parse(show.out);
  ASSERT_FALSE(j["profiles"].empty());
  for (const auto& row : j["profiles"]) EXPECT_EQ(row["profile"], "tomato") << row;
  EXPECT_EQ(j["tds_scale"], 500);
  EXPECT_EQ(j["profiles"][0]["tds_max_ppm"].get<double>(),
            j["profiles"][0]["ec_max_ms_cm"].get<double>() * 500);
  const auto unknown = run_cli({"profile", "show", "cactus"}, dir.file("nobody.sock"));
  EXPECT_EQ(unknown.code, kUsage);
  EXPECT_NE(unknown.err.find("unknown crop 'cactus'"), std::string::npos) << unknown.err;
  // Changing the profile is hydrod's: still exit 3.
  EXPECT_EQ(run_cli({"profile", "clear"}, dir.file("nobody.sock")).code, kUnreachable);
}

TEST(CliTest, VersionIsListedAndTakesMinusV) {
  const auto help = run_cli({"--help"}, "/nonexistent/hydrod.sock");
  EXPECT_NE(help.out.find("--version"), std::string::npos) << help.out;
  for (const auto& args : std::vector<std::vector<std::string>>{
           {"-V"}, {"--version"}, {"--timeout", "3", "-V"}}) {
    SCOPED_TRACE(testing::PrintToString(args));
    const auto r = run_cli(args, "/nonexistent/hydrod.sock");
    EXPECT_EQ(r.code, kOk) << r.err;
    EXPECT_EQ(r.out.rfind("hydroctl ", 0), 0u) << r.out;
  }
}

TEST(CliTest, BrokenDaemonRepliesAreFailures) {
  struct Case {
    const char* name;
    TestServer::Handler handler;
    const char* text;
  };
  const Case cases[] = {
      {"not json", [](const json&) { return std::optional<std::string>("hello"); },
       "not in the socket schema"},
      {"no reply", [](const json&) { return std::optional<std::string>(); },
       "closed the connection without a reply"},
      {"wrong id",
       [](const json& req) {
         json r = json::parse(ok_reply(req, json::object()));
         r["id"] = 999;
         return std::optional<std::string>(r.dump());
       },
       "answered request 999"},
      {"ok without result",
       [](const json& req) {
         return std::optional<std::string>(json{{"id", req["id"]}, {"ok", true}}.dump());
       },
       "without result"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    TempDir dir;
    TestServer server(dir.file("s.sock"), c.handler);
    const auto r = run_cli({"pause"}, server.path());
    EXPECT_EQ(r.code, kFailed);
    EXPECT_NE(r.err.find(c.text), std::string::npos) << r.err;
  }
}

// With every slot taken, hydroctl prints the server's reason, not "Broken
// pipe" or "hydrod answered request null" (issue 11).
TEST(CliTest, AFullServersReasonIsShown) {
  TempDir dir;
  boost::asio::io_context io;
  app::SocketConfig sc;
  sc.path = dir.file("full.sock");
  sc.max_clients = 1;
  app::ControlServer server(io, sc, [](const json& req, app::ControlServer::Reply reply, const app::ControlServer::Passed&) {
    reply(json{{"id", req["id"]}, {"ok", true}, {"result", json::object()}});
  });
  server.start();
  auto work = boost::asio::make_work_guard(io);
  std::thread loop([&] { io.run(); });
  const int holder = ::socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, sc.path.c_str(), sizeof addr.sun_path - 1);
  ASSERT_EQ(::connect(holder, reinterpret_cast<const sockaddr*>(&addr), sizeof addr), 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // accepted and counted
  for (int i = 0; i < 20; ++i) {
    const auto r = run_cli({"pause"}, sc.path);
    EXPECT_EQ(r.code, kFailed);
    EXPECT_NE(r.err.find("too many clients"), std::string::npos) << r.err;
  }
  ::close(holder);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(run_cli({"pause"}, sc.path).code, kOk);
  boost::asio::post(io, [&] { server.stop(); });
  work.reset();
  loop.join();
}

// hydroctl checks no ranges of its own: the daemon's parser (the one
// command table) refuses and says why, and hydroctl prints it (exit 1).
TEST(CliTest, RangesAreTheDaemonsAndItsReasonIsPrinted) {
  TempDir dir;
  TestServer server(dir.file("parse.sock"), [](const json& req) -> std::optional<std::string> {
    const auto parsed = app::parse_request(req, 1'714'557'600'000);
    if (!parsed.command) return error_reply(req, parsed.error_code, parsed.error_message);
    return ok_reply(req, json::object());
  });
  const struct {
    std::vector<std::string> args;
    const char* reason;
  } cases[] = {
      {{"dose", "ph_up", "700s"}, "ms: must be within [1, 600000], got 700000"},
      {{"calibrate", "ph", "--point", "15"}, "value: must be within [0, 14] for a pH reference, got 15"},
      {{"calibrate", "tds", "--point", "12000"}, "must be within [0, 5000], got 12000"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(testing::PrintToString(c.args));
    const auto r = run_cli(c.args, server.path());
    EXPECT_EQ(r.code, kFailed) << r.err;
    EXPECT_NE(r.err.find(c.reason), std::string::npos) << r.err;
  }
}

TEST(CliTest, SocketComesFromTheOption) {
  TempDir dir;
  TestServer server(dir.file("other.sock"), daemon_like);
  const auto r = run_cli({"--socket", server.path(), "pause"}, "/nonexistent/hydrod.sock");
  EXPECT_EQ(r.code, kOk) << r.err;
  const auto eq = run_cli({"--socket=" + server.path(), "--timeout", "2", "resume"},
                          "/nonexistent/hydrod.sock");
  EXPECT_EQ(eq.code, kOk) << eq.err;
  const auto after = run_cli({"status", "--json", "--socket", server.path()}, "/nonexistent");
  EXPECT_EQ(after.code, kOk) << after.err;
}

TEST(CliTest, TimeArguments) {
  struct Case {
    const char* text;
    std::optional<std::int64_t> ms;
  };
  ::setenv("TZ", "UTC", 1);
  ::tzset();
  const Case cases[] = {
      {"now", kNow},
      {"90s", kNow - 90'000},
      {"30m", kNow - 1'800'000},
      {"2h", kNow - 7'200'000},
      {"1.5d", kNow - 129'600'000},
      {"1w", kNow - 604'800'000},
      {"@1714557600", 1'714'557'600'000},
      {"2024-05-01", 1'714'521'600'000},
      {"2024-05-01T10:00", 1'714'557'600'000},
      {"2024-05-01 10:00:30", 1'714'557'630'000},
      {"2024-05-01T10:00:00Z", 1'714'557'600'000},
      {"2024-05-01T12:00:00+02:00", 1'714'557'600'000},
      {"yesterday", std::nullopt},
      {"2h ago", std::nullopt},
      {"2024-13-01", std::nullopt},
      {"2024-05-01T25:00", std::nullopt},
      {"2024-05-01T10:00+2", std::nullopt},
      {"-2h", std::nullopt},
      // Found with the history_time fuzz target (tests/fuzz): beyond int64 ms,
      // "1e300s" overflowed now - ms (UBSan) and "@1e300" gave a garbage time.
      {"1e300s", std::nullopt},
      {"1e300w", std::nullopt},
      {"@1e300", std::nullopt},
      {"@-1e300", std::nullopt},
      {"@253402300800", 253'402'300'800'000},
      // With a zone, after 2038 and before 1902: a 32-bit time_t (armhf)
      // cannot hold them, and timegm's -1 had read as 1969-12-31T23:59:59Z.
      {"2040-01-01T00:00:00Z", 2'208'988'800'000},
      {"2106-02-07T06:28:16Z", 4'294'967'296'000},
      {"1900-03-01T00:00+01:00", -2'203'894'800'000},
      {"1969-12-31T23:59:59Z", -1'000},
      // Issue 20, item 10: these were 1 March, 16 hours and a 25-hour zone.
      {"2024-02-30T00:00Z", std::nullopt},
      {"2024-02-30", std::nullopt},
      {"2023-02-29", std::nullopt},
      {"2024-02-29T00:00Z", 1'709'164'800'000},
      {"0x10h", std::nullopt},
      {"@0x10", std::nullopt},
      {"2024-05-01T10:00+25:00", std::nullopt},
      {"2024-05-01T10:00+14:00", 1'714'507'200'000},
      {"2024-05-01T10:00-12:00", 1'714'600'800'000},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.text);
    EXPECT_EQ(parse_time_arg(c.text, kNow), c.ms);
  }
}

TEST(CliTest, ConfigCheckValidatesTheWholeFileOffline) {
  TempDir dir;
  const auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir.file(name)) << text;
    return dir.file(name);
  };
  const auto good = write("good.json", "// defaults everywhere else\n"
                          "{ \"serial\": {\"port\": \"/dev/ttyACM0\"}, \"history\": {\"retention_days\": 30} }\n");
  auto r = run_cli({"config", "check", good}, "/nonexistent");
  EXPECT_EQ(r.code, kOk) << r.err;
  EXPECT_NE(r.out.find(good + ": ok"), std::string::npos) << r.out;

  const auto bad = write("bad.json", R"({"history": {"retension_days": 30}, "serial": {"baud": -1}})");
  r = run_cli({"config", "check", bad}, "/nonexistent");
  EXPECT_EQ(r.code, kFailed);
  EXPECT_NE(r.err.find("history.retension_days"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("serial.baud"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("hydrod would refuse this file"), std::string::npos) << r.err;
  // --json: each error with its path, the same exit code.
  r = run_cli({"config", "check", bad, "--json"}, "/nonexistent");
  EXPECT_EQ(r.code, kFailed);
  const auto j = json::parse(r.out);
  EXPECT_EQ(j["ok"], false);
  std::vector<std::string> paths;
  for (const auto& e : j["errors"]) paths.push_back(e["path"]);
  EXPECT_NE(std::find(paths.begin(), paths.end(), "history.retension_days"), paths.end()) << j;
  EXPECT_NE(std::find(paths.begin(), paths.end(), "serial.baud"), paths.end()) << j;
  r = run_cli({"config", "check", good, "--json"}, "/nonexistent");
  EXPECT_EQ(r.code, kOk) << r.err;
  EXPECT_EQ(json::parse(r.out)["ok"], true);

  const auto broken = write("broken.json", "{\n  \"history\": {,}\n}\n");
  r = run_cli({"config", "check", broken}, "/nonexistent");
  EXPECT_EQ(r.code, kFailed);
  EXPECT_NE(r.err.find("broken.json:2:"), std::string::npos) << r.err;

  // These crashed `config check` (exit 134 and 139) and a reloading hydrod.
  const auto overflow = write("overflow.json", "{\n  \"control\": {\"mix_s\": 1e999}\n}\n");
  r = run_cli({"config", "check", overflow}, "/nonexistent");
  EXPECT_EQ(r.code, kFailed);
  EXPECT_NE(r.err.find("overflow.json:2:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("number overflow parsing '1e999'"), std::string::npos) << r.err;
  json deep_config = {{"serial", {{"port", "/dev/ttyACM0"}}}, {"fis", fis::default_fis_json()}};
  deep_config["fis"]["rules"][0] = "IF " + std::string(50000, '(') + "ph IS normal" +
                                   std::string(50000, ')') + " THEN ph_up IS fast";
  const auto deep = write("deep.json", deep_config.dump());
  r = run_cli({"config", "check", deep}, "/nonexistent");
  EXPECT_EQ(r.code, kFailed);
  EXPECT_NE(r.err.find("nested deeper than 32 levels"), std::string::npos) << r.err.substr(0, 2000);

  r = run_cli({"config", "check", dir.file("missing.json")}, "/nonexistent");
  EXPECT_EQ(r.code, kFailed);
  EXPECT_NE(r.err.find("missing.json"), std::string::npos) << r.err;

  // Issue 20, item 10: a FIFO hung `config check` (and a reloading hydrod),
  // a directory read as "invalid JSON 1:1".
  ASSERT_EQ(::mkfifo(dir.file("fifo.json").c_str(), 0600), 0);
  r = run_cli({"config", "check", dir.file("fifo.json")}, "/nonexistent");
  EXPECT_EQ(r.code, kFailed);
  EXPECT_NE(r.err.find("fifo.json: is a FIFO, not a regular file"), std::string::npos) << r.err;
  r = run_cli({"config", "check", dir.path()}, "/nonexistent");
  EXPECT_EQ(r.code, kFailed);
  EXPECT_NE(r.err.find("is a directory, not a regular file"), std::string::npos) << r.err;
}

TEST(CliTest, PortsListsWithoutADaemon) {
  const auto r = run_cli({"ports"}, "/nonexistent");
  EXPECT_EQ(r.code, kOk) << r.err;
  EXPECT_FALSE(r.out.empty());
  const auto j = run_cli({"ports", "--json"}, "/nonexistent");
  ASSERT_EQ(j.code, kOk) << j.err;
  EXPECT_TRUE(json::parse(j.out).is_array());
}

}  // namespace
}  // namespace hydro::cli::test
