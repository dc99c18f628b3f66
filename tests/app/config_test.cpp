// hydrod config composition: defaults, the APP sections, and that every
// error is reported with its path and nothing is half-applied.
#include "hydro/config/hydrod.hpp"

#include <gtest/gtest.h>

#include <ostream>
#include "../param_name.hpp"

#include <cstdio>
#include <fstream>
#include <string>

namespace {

using hydro::app::parse_config;
using hydro::config::Issues;

// `serial` has no default (there is no safe default port); every other
// section may be omitted.
nlohmann::json parse(const std::string& text) {
  auto j = hydro::config::parse_json_text(text, "test");
  if (j.is_object() && !j.contains("serial")) j["serial"] = {{"port", "/dev/ttyACM0"}};
  return j;
}

TEST(AppConfig, EmptyFileGivesDocumentedDefaults) {
  Issues issues;
  auto cfg = parse_config(parse("{}"), issues);
  ASSERT_TRUE(cfg) << issues.str();
  EXPECT_EQ(cfg->app.state_dir, "/var/lib/hydroctl");
  EXPECT_EQ(cfg->app.socket.path, "/run/hydroctl/hydrod.sock");
  EXPECT_EQ(cfg->app.socket.mode, 0660u);
  EXPECT_EQ(cfg->app.socket.group, "");
  EXPECT_EQ(cfg->app.socket.max_clients, 16);
  EXPECT_EQ(cfg->app.socket.idle_timeout_s, 30);
  EXPECT_EQ(cfg->app.log.level, "info");
  EXPECT_EQ(cfg->app.log.target, hydro::app::LogTarget::console);
  EXPECT_EQ(cfg->app.sampling.interval_s, 2.0);
  EXPECT_EQ(cfg->app.sampling.read_samples, 9);
  // Every owner's section is composed, with its defaults.
  ASSERT_NE(cfg->fis, nullptr);
  // The shipped FIS: the paper's far from the band (10.55 / 324: 1800.944 ms),
  // its `off` term near it (pH 4.54: less than the paper's 689 ms).
  EXPECT_NEAR((*cfg->fis)(10.55, 324).ph_down_ms, 1800.944, 0.001);
  EXPECT_LT((*cfg->fis)(4.54, 272).ph_up_ms, 689.0);
  EXPECT_EQ(cfg->serial.port.path, "/dev/ttyACM0");
  EXPECT_EQ(cfg->controller.control.mix_s, 60);
  EXPECT_EQ(cfg->history.flush_interval_s, 60);
  EXPECT_FALSE(cfg->telemetry.mqtt.enabled);
}

TEST(AppConfig, ShippedConfigsAreValid) {
  for (const char* file : {HYDRO_SOURCE_DIR "/config/hydroctl.json", HYDRO_SOURCE_DIR "/config/demo.json"}) {
    Issues issues;
    EXPECT_TRUE(hydro::app::parse_config_file(file, issues)) << file << ":\n" << issues.str();
  }
}

TEST(AppConfig, ReportsErrorsOfEverySectionTogether) {
  Issues issues;
  auto cfg = parse_config(parse(R"({
    "fis": {"rules": []},
    "serial": {"baud": "fast"},
    "control": {"mix_s": -1},
    "history": {"retention_days": 0},
    "mqtt": {"enabled": "yes"},
    "socket": {"mode": "0777"}
  })"),
                          issues);
  EXPECT_FALSE(cfg);
  for (const char* path : {"fis", "serial.", "control.mix_s", "history.retention_days", "mqtt.enabled",
                           "socket.mode"}) {
    bool found = false;
    for (const auto& e : issues.errors()) found |= e.path.rfind(path, 0) == 0;
    EXPECT_TRUE(found) << "no error at " << path << " in:\n" << issues.str();
  }
}

TEST(AppConfig, ReadsAppSections) {
  Issues issues;
  auto cfg = parse_config(parse(R"({
    // comments are allowed
    "state_dir": "/tmp/x",
    "socket": {"path": "/tmp/x/s.sock", "mode": "0600", "group": "dialout",
               "max_clients": 4, "idle_timeout_s": 5},
    "log": {"level": "debug", "target": "journal"}
  })"),
                          issues);
  ASSERT_TRUE(cfg) << issues.str();
  EXPECT_EQ(cfg->app.state_dir, "/tmp/x");
  EXPECT_EQ(cfg->app.socket.path, "/tmp/x/s.sock");
  EXPECT_EQ(cfg->app.socket.mode, 0600u);
  EXPECT_EQ(cfg->app.socket.group, "dialout");
  EXPECT_EQ(cfg->app.socket.max_clients, 4);
  EXPECT_EQ(cfg->app.socket.idle_timeout_s, 5);
  EXPECT_EQ(cfg->app.log.level, "debug");
  EXPECT_EQ(cfg->app.log.target, hydro::app::LogTarget::journal);
}

struct BadCase {
  const char* json;
  const char* error;  // expected "path: message" (prefix of the message)
};
// ctest lists a case by this, not as a dump of its bytes.
void PrintTo(const BadCase& c, std::ostream* os) { *os << c.error; }

class AppConfigErrors : public ::testing::TestWithParam<BadCase> {};

TEST_P(AppConfigErrors, NamesThePath) {
  Issues issues;
  auto cfg = parse_config(parse(GetParam().json), issues);
  EXPECT_FALSE(cfg);
  ASSERT_FALSE(issues.ok());
  bool found = false;
  for (const auto& e : issues.errors()) found |= e.str().rfind(GetParam().error, 0) == 0;
  EXPECT_TRUE(found) << "expected an error starting with \"" << GetParam().error
                     << "\", got:\n" << issues.str();
}

INSTANTIATE_TEST_SUITE_P(
    Table, AppConfigErrors,
    ::testing::Values(
        BadCase{R"({"colour": 1})", "colour: unknown key"},
        BadCase{R"([])", "(root): must be an object"},
        BadCase{R"({"sampling": {"interval_s": 0.01}})", "sampling.interval_s: must be within"},
        BadCase{R"({"sampling": {"read_samples": 16}})", "sampling.read_samples: must be within"},
        BadCase{R"({"fis": 3})", "fis: must be a"},
        BadCase{R"({"state_dir": "var/lib"})", "state_dir: must be an absolute path"},
        BadCase{R"({"state_dir": ""})", "state_dir: must not be empty"},
        BadCase{R"({"state_dir": 3})", "state_dir: must be a string"},
        BadCase{R"({"socket": 1})", "socket: must be a"},
        BadCase{R"({"socket": {"path": "rel.sock"}})", "socket.path: must be an absolute path"},
        BadCase{R"({"socket": {"mode": "0666"}})", "socket.mode: must not grant access to others"},
        BadCase{R"({"socket": {"mode": "0460"}})", "socket.mode: must let the owner read and write"},
        BadCase{R"({"socket": {"mode": "rw"}})", "socket.mode: must be an octal mode"},
        BadCase{R"({"socket": {"mode": 660}})", "socket.mode: must be a string"},
        BadCase{R"({"socket": {"max_clients": 0}})", "socket.max_clients: must be within [1, 256]"},
        BadCase{R"({"socket": {"idle_timeout_s": 1.5}})", "socket.idle_timeout_s: must be an integer"},
        BadCase{R"({"socket": {"pth": "/x"}})", "socket.pth: unknown key"},
        BadCase{R"({"log": {"level": "loud"}})", "log.level: must be one of trace, debug"},
        BadCase{R"({"log": {"target": "file"}})", "log.target: must be one of console, journal"}),
    [](const auto& i) { return hydro::test::param_name(i.param.error, i.index); });

TEST(AppConfig, ReportsEveryErrorTogether) {
  Issues issues;
  auto cfg = parse_config(
      parse(R"({"state_dir": "x", "socket": {"mode": "0777"}, "log": {"level": 1}, "extra": {}})"),
      issues);
  EXPECT_FALSE(cfg);
  EXPECT_EQ(issues.errors().size(), 4u) << issues.str();
}

TEST(AppConfig, FileErrorsNameTheFileAndLine) {
  const std::string file = ::testing::TempDir() + "/hydrod-bad.json";
  {
    std::ofstream out(file);
    out << "{\n  \"state_dir\": \"/tmp\",\n  oops\n}\n";
  }
  Issues issues;
  EXPECT_FALSE(hydro::app::parse_config_file(file, issues));
  ASSERT_EQ(issues.errors().size(), 1u);
  EXPECT_EQ(issues.errors()[0].path, "(file)");
  EXPECT_NE(issues.errors()[0].message.find(file + ":3:"), std::string::npos)
      << issues.errors()[0].message;
  std::remove(file.c_str());

  Issues missing;
  EXPECT_FALSE(hydro::app::parse_config_file("/nonexistent/hydrod.json", missing));
  EXPECT_NE(missing.str().find("cannot open"), std::string::npos) << missing.str();
}

}  // namespace
