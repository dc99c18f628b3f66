// Issue 11's crash findings, each reproduced against a real hydrod on
// mega-sim: input that used to kill or abort the daemon must now get a clear
// error, leave it running on its old config, and dose nothing.
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "e2e_rig.hpp"

namespace {

using hydro::apptest::on_time_ms;
using hydro::apptest::Rig;
using hydro::apptest::start_sim;
using nlohmann::json;
using namespace std::chrono_literals;

// The shipped FIS with its first rule replaced.
json with_rule(json config, const std::string& rule) {
  std::ifstream in(std::string(HYDRO_SOURCE_DIR) + "/config/hydroctl.json");
  std::stringstream text;
  text << in.rdbuf();
  json fis = json::parse(text.str(), nullptr, true, /*ignore_comments=*/true)["fis"];
  fis["rules"][0] = rule;
  config["fis"] = fis;
  return config;
}

std::string nested_parens(int n) {
  return "IF " + std::string(static_cast<std::size_t>(n), '(') + "ph IS normal" +
         std::string(static_cast<std::size_t>(n), ')') + " THEN ph_up IS fast";
}
std::string repeated_not(int n) {
  std::string r = "IF ";
  for (int i = 0; i < n; ++i) r += "NOT ";
  return r + "ph IS normal THEN ph_up IS fast";
}

struct HostileConfig {
  const char* name;
  std::string text;
  const char* error_part;  // in the reload reply's details
};

std::vector<HostileConfig> hostile_configs(const json& good) {
  auto overflow = good.dump();
  overflow.insert(overflow.find('{') + 1, "\"x_overflow\": 1e999, ");
  return {
      {"number_overflow", overflow, "number overflow parsing '1e999'"},
      {"negative_overflow", "{\"control\": {\"mix_s\": -1e400}}", "number overflow parsing '-1e400'"},
      {"parens_50000", with_rule(good, nested_parens(50000)).dump(), "nested deeper than 32 levels"},
      {"not_100000", with_rule(good, repeated_not(100000)).dump(), "nested deeper than 32 levels"},
      {"json_nesting", "{\"a\":" + std::string(100000, '[') + std::string(100000, ']') + "}",
       "nested deeper than 64 levels"},
  };
}

TEST(HostileInput, SocketNumbersAndNestingGetErrorsAndNothingIsDosed) {
  Rig rig(start_sim({"--ph", "6.0", "--tds-ppm", "1200"}));
  auto& d = rig.start_hydrod();
  ASSERT_TRUE(d.wait_for([](const json& s) { return s["link"]["up"] == true; }, 30s));
  struct Case {
    std::string line;
    const char* message_part;
  };
  const std::vector<Case> cases = {
      {R"({"id":1e999})", "number overflow parsing '1e999'"},
      {R"({"id":1,"cmd":"status","x":-1e400})", "number overflow parsing '-1e400'"},
      {"{\"id\":" + std::string(100, '[') + std::string(100, ']') + "}", "nested deeper than 64"},
      {R"({"id":2,"cmd":"dose","pump":"ph_up","ms":1e308})", "got 1e+308"},
      {R"({"id":3,"cmd":"dose","pump":"ph_up","ms":18446744073709551615})",
       "got 18446744073709551615"},
  };
  hydro::apptest::Client c(d.socket_path());
  for (const auto& tc : cases) {
    SCOPED_TRACE(tc.line);
    ASSERT_TRUE(c.send(tc.line + "\n"));
    auto r = c.reply();
    ASSERT_TRUE(r);
    EXPECT_EQ((*r)["ok"], false);
    EXPECT_EQ((*r)["error"]["code"], "bad_request") << *r;
    EXPECT_NE((*r)["error"]["message"].get<std::string>().find(tc.message_part), std::string::npos)
        << *r;
  }
  ASSERT_TRUE(d.running());
  ASSERT_TRUE(c.send(R"({"id":9,"cmd":"status"})" "\n"));
  auto r = c.reply();
  ASSERT_TRUE(r);
  EXPECT_EQ((*r)["ok"], true);
  for (const char* pump : {"ph_up", "ph_down", "ab_mix", "water"})
    EXPECT_EQ(on_time_ms(rig.sim(), pump), 0) << pump;
  rig.stop_hydrod();
}

TEST(HostileInput, ReloadAndSighupWithAHostileConfigKeepTheRunningOne) {
  Rig rig(start_sim({"--ph", "6.0", "--tds-ppm", "1200"}));
  auto& d = rig.start_hydrod();
  const auto good = d.config();
  for (const auto& bad : hostile_configs(good)) {
    SCOPED_TRACE(bad.name);
    d.write_config(bad.text);
    d.signal(SIGHUP);
    auto reply = d.request({{"cmd", "reload"}});
    ASSERT_TRUE(d.running()) << d.log();
    EXPECT_EQ(reply["error"]["code"], "refused") << reply;
    EXPECT_NE(reply["error"]["details"].dump().find(bad.error_part), std::string::npos) << reply;
    EXPECT_EQ(d.status()["band"]["ph_min"], 5.5);
  }
  d.write_config(good.dump());
  for (const char* pump : {"ph_up", "ph_down", "ab_mix", "water"})
    EXPECT_EQ(on_time_ms(rig.sim(), pump), 0) << pump;
  rig.stop_hydrod();
}

// hydrod exits 78 (EX_CONFIG: systemd's RestartPreventExitStatus) on any bad
// config, instead of dying by a signal and being restarted in a loop.
TEST(HostileInput, HostileConfigAtStartupExits78) {
  const auto dir = hydro::apptest::make_temp_dir("hydro-hostile");
  const json good = {{"state_dir", dir + "/state"}, {"serial", {{"port", dir + "/tty"}}}};
  for (const auto& bad : hostile_configs(good)) {
    SCOPED_TRACE(bad.name);
    const auto file = dir + "/" + bad.name + ".json";
    std::ofstream(file) << bad.text;
    const pid_t pid = ::fork();
    if (pid == 0) {
      const std::string log = dir + "/" + bad.name + ".log";
      (void)!::freopen(log.c_str(), "w", stderr);
      (void)!::freopen(log.c_str(), "a", stdout);
      ::execl(HYDRO_HYDROD, HYDRO_HYDROD, "--config", file.c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status);
    EXPECT_EQ(WEXITSTATUS(status), 78);
    EXPECT_NE(hydro::apptest::read_file(dir + "/" + bad.name + ".log").find(bad.error_part),
              std::string::npos);
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
