// Issue 8's end-to-end goal: real hydrod with the shipped config (at the
// demo's timing) and the real firmware in mega-sim bring reservoirs that are
// not the calibrated one into the band from pH 3 to 11 with no pH Up/Down
// reversal. And `hydroctl fis tune` on a history recorded the same way.
// Every run prints its figures (cycles, reversals, overshoot) for the report.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <regex>
#include <string>

#include "demo_timing.hpp"
#include "e2e_rig.hpp"
#include "hydro/common/config_reader.hpp"
#include "hydroctl_process.hpp"

namespace {

using hydro::apptest::HydrodProcess;
using hydro::apptest::Rig;
using hydro::apptest::shipped_at_demo_timing;
using hydro::apptest::start_sim;
using hydro::ctltest::hydroctl;
using hydro::ctltest::Ran;
using nlohmann::json;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

bool in_band(const json& s) {
  return s["ph"].is_number() && s["tds_ppm"].is_number() && s["ph"] >= 5.5 && s["ph"] <= 6.5 &&
         s["tds_ppm"] >= 1050 && s["tds_ppm"] <= 1400;
}

struct Figures {
  int cycles = 0, reversals = 0, ph_doses = 0;
  double overshoot_ph = 0;  // past the band's far edge, in the probe's readings
  std::string doses;        // "ph_up 403, ph_up 328, ..."
};

Figures figures(HydrodProcess& d, double start_ph) {
  const auto r = d.request({{"cmd", "history"}, {"kinds", {"doses", "readings", "cycles"}}});
  EXPECT_EQ(r["ok"], true) << r;
  const json& h = r["result"];
  Figures f;
  std::string last;
  for (const auto& dose : h["doses"]) {
    const std::string pump = dose["pump"];
    f.doses += (f.doses.empty() ? "" : ", ") + pump + " " + std::to_string(dose["pulse_ms"].get<int>());
    if (pump != "ph_up" && pump != "ph_down") continue;
    ++f.ph_doses;
    if (!last.empty() && pump != last) ++f.reversals;
    last = pump;
  }
  for (const auto& c : h["cycles"]) f.cycles += c["to"] == "dosing" ? 1 : 0;
  for (const auto& row : h["readings"]) {
    if (!row["ph"].is_number()) continue;
    const double ph = row["ph"];
    f.overshoot_ph = std::max(f.overshoot_ph, start_ph < 5.5 ? ph - 6.5 : 5.5 - ph);
  }
  return f;
}

struct Plant {
  const char* name;
  std::vector<std::string> args;  // mega-sim's plant options
};
// Three reservoirs a grower meets, each inside what the per-dose caps let
// any policy fix within a test's time at the demo's timing (control-bench
// with the same config: at most 4 cycles, oracle <= 3). Harder ones (buffers
// x2, pH Down x0.5 from pH 11) need 5 capped cycles: control-bench covers them.
const Plant kPlants[] = {
    {"soft_water", {"--buffer-scale", "0.5"}},
    {"hard_water", {"--buffer-scale", "1.5"}},
    // A strong pH Down after a weak pH Up: the overshoot risk from alkaline starts.
    {"weak_up_strong_down", {"--ph-up-strength", "0.5", "--ph-down-strength", "2", "--ab-strength", "0.7"}},
};
// gtest names the parameter in the test's description; not as bytes.
void PrintTo(const Plant& p, std::ostream* os) { *os << p.name; }
const double kStarts[] = {3.0, 4.5, 9.5, 11.0};

class PlantVariations : public ::testing::TestWithParam<std::tuple<Plant, double>> {};

TEST_P(PlantVariations, EndInBandWithoutAReversal) {
  const auto& [plant, start_ph] = GetParam();
  auto args = plant.args;
  args.insert(args.end(), {"--ph", std::to_string(start_ph), "--tds-ppm", "1200"});
  Rig rig(start_sim(args));
  auto& d = rig.start_hydrod(shipped_at_demo_timing());
  json last;
  // Up to 4 cycles of ~20 s at the demo timing (hard water from pH 11: ~85 s).
  const bool reached = d.wait_for(in_band, 110s, &last);
  const Figures f = figures(d, start_ph);
  // For the report: grep "plant run:" in the test log.
  std::cout << "plant run: " << plant.name << " from pH " << start_ph << ": " << (reached ? "in band" : "NOT in band")
            << ", cycles " << f.cycles << ", pH doses " << f.ph_doses << ", reversals " << f.reversals
            << ", overshoot " << std::max(0.0, f.overshoot_ph) << " pH; doses: " << f.doses << std::endl;
  EXPECT_TRUE(reached) << last.dump(2);
  EXPECT_EQ(f.reversals, 0) << f.doses;
  const auto bulk = rig.sim().state();
  EXPECT_GE(bulk["ph"].get<double>(), 5.5) << bulk;
  EXPECT_LE(bulk["ph"].get<double>(), 6.5) << bulk;
  rig.stop_hydrod();
}

INSTANTIATE_TEST_SUITE_P(Shipped, PlantVariations, ::testing::Combine(::testing::ValuesIn(kPlants),
                                                                      ::testing::ValuesIn(kStarts)),
                         [](const auto& p) {
                           std::string ph = std::to_string(std::get<1>(p.param));
                           ph = ph.substr(0, ph.find('.') + 2);
                           std::replace(ph.begin(), ph.end(), '.', '_');
                           return std::string(std::get<0>(p.param).name) + "_from_ph_" + ph;
                         });

// "  after : in band 10/10, cycles to band 17 (max 3), runs with a reversal 0, runs crossing the band 0 ..."
std::array<int, 4> tune_line(const std::string& out, const std::string& label) {
  const std::regex re(label + R"( *: in band (\d+)/\d+, cycles to band (\d+) \(max \d+\), runs with a reversal (\d+), runs crossing the band (\d+))");
  std::smatch m;
  if (!std::regex_search(out, m, re)) return {-1, -1, -1, -1};
  return {std::stoi(m[1]), std::stoi(m[2]), std::stoi(m[3]), std::stoi(m[4])};
}

// A soft-water history from the real daemon, copied off as a grower would,
// tuned: the config it writes passes `config check`, and the tuned FIS
// does no worse than the shipped one on the fitted plant.
TEST(FisTuneEndToEnd, TunesFromARealHistory) {
  Rig rig(start_sim({"--buffer-scale", "0.5", "--ph", "3.5", "--tds-ppm", "1200"}));
  auto& d = rig.start_hydrod(shipped_at_demo_timing());
  ASSERT_TRUE(d.wait_for(in_band, 85s));
  std::this_thread::sleep_for(8s);  // the last cycle's settled readings, flushed
  const std::string config = d.config_path();
  const std::string db = (fs::path(config).parent_path() / "state" / "history.sqlite").string();
  rig.stop_hydrod();
  const std::string dir = hydro::apptest::make_temp_dir("hydroctl-tune");
  fs::copy_file(db, dir + "/history.sqlite");
  const std::string tuned = dir + "/tuned.json";
  const Ran r = hydroctl("fis tune --history " + dir + "/history.sqlite --config " + config + " --out " + tuned);
  std::cout << r.out;
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("pH Up"), std::string::npos) << r.out;
  const auto before = tune_line(r.out, "before"), after = tune_line(r.out, "after");
  ASSERT_GE(before[0], 0) << r.out;
  ASSERT_GE(after[0], 0) << r.out;
  EXPECT_GE(after[0], before[0]) << "in band";
  EXPECT_LE(after[2], before[2]) << "reversals";
  EXPECT_LE(after[3], before[3]) << "crossings";
  if (after[0] == before[0] && after[2] == before[2] && after[3] == before[3]) {
    EXPECT_LE(after[1], before[1]) << "cycles";
  }
  const Ran check = hydroctl("config check " + tuned);
  EXPECT_EQ(check.code, 0) << check.out;
  // Errors: too few doses (a fresh database of a daemon that dosed nothing)
  // and a missing file name what is wrong.
  const Ran missing = hydroctl("fis tune --history " + dir + "/nope.sqlite --config " + config);
  EXPECT_EQ(missing.code, 1);
  EXPECT_NE(missing.out.find("nope.sqlite"), std::string::npos) << missing.out;
  fs::remove_all(dir);
}

TEST(FisTuneEndToEnd, ADatabaseWithoutDosesIsAClearError) {
  Rig rig(start_sim({"--ph", "6.0", "--tds-ppm", "1200"}));  // in band: nothing to dose
  auto& d = rig.start_hydrod(shipped_at_demo_timing());
  ASSERT_TRUE(d.wait_for([](const json& s) { return s["ph"].is_number(); }, 30s));
  std::this_thread::sleep_for(4s);
  const std::string config = d.config_path();
  const std::string db = (fs::path(config).parent_path() / "state" / "history.sqlite").string();
  rig.stop_hydrod();
  const Ran r = hydroctl("fis tune --history " + db + " --config " + config);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("has 0 dose cycle(s)"), std::string::npos) << r.out;
  const Ran bad = hydroctl("fis tune --history " + db + " --config " + db);
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.out.find("(file)"), std::string::npos) << bad.out;
}

}  // namespace
