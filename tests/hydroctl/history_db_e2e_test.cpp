// `hydroctl history --db` against a real hydrod: the hydroctl process asks
// the daemon (running on mega-sim with the real firmware), then the daemon
// stops, its file is copied, and the same hydroctl command with --db on the
// copy prints the same bytes: JSON, and the SVG with the config's band.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <set>
#include <string>

#include "e2e_rig.hpp"
#include "hydroctl_process.hpp"

namespace {

using hydro::apptest::Rig;
using hydro::ctltest::Ran;
using hydro::apptest::start_sim;
using nlohmann::json;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

// hydroctl as a process of its own, in UTC.
Ran hydroctl(const std::string& args) { return hydro::ctltest::hydroctl(args, "TZ=UTC"); }

TEST(HistoryDbEndToEnd, ACopiedDatabasePrintsWhatTheDaemonPrinted) {
  // An alkaline start: hydrod doses pH Down (the issue's plot).
  Rig rig(start_sim({"--ph", "7.6", "--tds-ppm", "1150"}));
  auto& d = rig.start_hydrod();
  ASSERT_TRUE(d.wait_for([](const json& s) { return s["today"]["ph_down"]["ms"].get<double>() > 0; },
                         90s));
  // Paused with every pump off, no dose or fill changes state any more; the
  // range ends 5 s back, so every reading in it is flushed (every 2 s).
  ASSERT_EQ(d.request({{"cmd", "pause"}})["ok"], true);
  ASSERT_TRUE(d.wait_for(
      [](const json& st) {
        for (const auto& [pump, p] : st["pumps"].items())
          if (p["on"] == true) return false;
        return true;
      },
      30s));
  std::this_thread::sleep_for(6s);
  const long long until_s = std::chrono::duration_cast<std::chrono::seconds>(
                                std::chrono::system_clock::now().time_since_epoch()).count() - 5;
  const std::string range =
      "--since @" + std::to_string(until_s - 600) + " --until @" + std::to_string(until_s);
  const std::string svg = d.config_path() + ".svg";
  const std::string socket = "--socket " + d.socket_path() + " ";
  const Ran live_json = hydroctl(socket + "history " + range + " --json");
  const Ran live_svg = hydroctl(socket + "history " + range + " --svg " + svg);
  ASSERT_EQ(live_json.code, 0) << live_json.out;
  ASSERT_EQ(live_svg.code, 0) << live_svg.out;
  const std::string live_plot = hydro::apptest::read_file(svg);
  fs::remove(svg);
  ASSERT_NE(live_json.out.find("\"pump\": \"ph_down\""), std::string::npos) << live_json.out.substr(0, 2000);
  ASSERT_NE(live_plot.find("band 5.50\u20136.50 (config)"), std::string::npos);
  const std::string config = d.config_path();
  rig.stop_hydrod();

  const std::string laptop = hydro::apptest::make_temp_dir("hydroctl-laptop");
  const std::string copy = laptop + "/history.sqlite";
  fs::copy_file(fs::path(config).parent_path() / "state" / "history.sqlite", copy);
  // No daemon now: the socket leads nowhere.
  const std::string db = "--socket " + laptop + "/none.sock history --db " + copy + " --config " + config + " ";
  const Ran db_json = hydroctl(db + range + " --json");
  const Ran db_svg = hydroctl(db + range + " --svg " + svg);
  EXPECT_EQ(db_json.code, 0) << db_json.out;
  EXPECT_TRUE(db_json.out == live_json.out) << db_json.out.substr(0, 1000) << "\n--\n" << live_json.out.substr(0, 1000);
  EXPECT_TRUE(db_svg.out == live_svg.out) << db_svg.out << live_svg.out;
  EXPECT_TRUE(hydro::apptest::read_file(svg) == live_plot) << "the SVG differs";
  fs::remove(svg);
  std::set<std::string> files;
  for (const auto& e : fs::directory_iterator(laptop)) files.insert(e.path().filename().string());
  EXPECT_EQ(files, std::set<std::string>{"history.sqlite"}) << "no -wal or -shm beside the copy";
  fs::remove_all(laptop);
}

}  // namespace
