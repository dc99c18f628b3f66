// What a reload may change: the file is parsed once and the restart-only
// sections are compared as typed values, not as raw JSON.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>

#include "hydro/app/reload.hpp"

namespace hydro::app {
namespace {

using nlohmann::json;

class ReloadTest : public ::testing::Test {
 protected:
  ReloadTest() {
    base_ = config::load_json_file(HYDRO_SOURCE_DIR "/config/demo.json");
    file_ = (std::filesystem::path(::testing::TempDir()) / "reload_test.json").string();
    write(base_);
    config::Issues issues;
    running_ = *load_config(file_, {}, issues);
  }
  void write(const json& j) { std::ofstream(file_) << j.dump(2); }
  // The running config against the file with `edit` applied.
  Reload reload_with(const std::function<void(json&)>& edit) {
    auto j = base_;
    edit(j);
    write(j);
    return prepare_reload(file_, {}, running_);
  }

  json base_;
  std::string file_;
  HydrodConfig running_;
};

TEST_F(ReloadTest, AnUnchangedFileChangesNothingThatWaitsForARestart) {
  const auto r = prepare_reload(file_, {}, running_);
  ASSERT_TRUE(r.config);
  EXPECT_TRUE(r.restart_only.empty());
}

TEST_F(ReloadTest, EachRestartOnlySectionIsNamedWhenItsValueChanges) {
  const auto r = reload_with([](json& j) {
    j["socket"]["max_clients"] = 3;
    j["serial"]["retries"] = 5;
    j["history"]["batch_rows"] = 7;
    j["mqtt"]["device_id"] = "rack9";
  });
  ASSERT_TRUE(r.config);
  EXPECT_EQ(r.restart_only, (std::vector<std::string>{"socket", "serial", "history", "mqtt"}));
}

// Alerts are reloaded (the daemon hands them to its alert service, which
// keeps the queued ones): not a restart-only section.
TEST_F(ReloadTest, AlertsAreTakenByAReload) {
  const auto r = reload_with([](json& j) {
    j["alerts"]["repeat_h"] = 3;
    j["alerts"]["channels"] = {{{"type", "webhook"}, {"url", "http://127.0.0.1:9/hook"}}};
  });
  ASSERT_TRUE(r.config);
  EXPECT_TRUE(r.restart_only.empty());
  auto applied = running_;
  take_reloadable(applied, *r.config);
  EXPECT_EQ(applied.alerts.repeat_h, 3);
  ASSERT_EQ(applied.alerts.channels.size(), 1u);
  EXPECT_EQ(applied.alerts.channels[0].url, "http://127.0.0.1:9/hook");
}

TEST_F(ReloadTest, TheSameValuesWrittenDifferentlyAreNoChange) {
  // Spelled out at their defaults: the typed values are the same.
  const auto r = reload_with([](json& j) {
    j["history"]["batch_rows"] = 500;        // the default
    j["history"]["flush_interval_s"] = 5.0;  // demo.json's 5, as a float
  });
  ASSERT_TRUE(r.config);
  EXPECT_TRUE(r.restart_only.empty());
}

TEST_F(ReloadTest, ControlChangesApplyAtOnceAndRestartOnlyOnesKeepTheirRunningValue) {
  const auto r = reload_with([](json& j) {
    j["sampling"]["interval_s"] = 7.5;
    j["socket"]["max_clients"] = 3;
  });
  ASSERT_TRUE(r.config);
  auto applied = running_;
  take_reloadable(applied, *r.config);
  EXPECT_EQ(applied.app.sampling.interval_s, 7.5);
  EXPECT_EQ(applied.app.socket.max_clients, running_.app.socket.max_clients);
}

TEST_F(ReloadTest, AnInvalidFileGivesEveryErrorWithItsPathAndNoConfig) {
  const auto r = reload_with([](json& j) {
    j["sampling"]["interval_s"] = -1;
    j["socket"]["max_clients"] = "many";
  });
  EXPECT_FALSE(r.config);
  ASSERT_EQ(r.errors.size(), 2u);
  const auto joined = r.errors[0] + "\n" + r.errors[1];
  EXPECT_NE(joined.find("sampling.interval_s: "), std::string::npos) << joined;
  EXPECT_NE(joined.find("socket.max_clients: "), std::string::npos) << joined;
}

TEST_F(ReloadTest, OverridesHoldAcrossAReload) {
  Overrides o;
  o.socket_path = "/tmp/elsewhere.sock";
  config::Issues issues;
  const auto running = *load_config(file_, o, issues);
  const auto r = prepare_reload(file_, o, running);
  ASSERT_TRUE(r.config);
  EXPECT_EQ(r.config->app.socket.path, "/tmp/elsewhere.sock");
  EXPECT_TRUE(r.restart_only.empty());
}

}  // namespace
}  // namespace hydro::app
