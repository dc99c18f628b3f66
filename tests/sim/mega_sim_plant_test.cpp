// mega-sim's plant options (--buffer-scale, --ph-up-strength, --ph-down-strength,
// --ab-strength): a real mega-sim with the real firmware doses through the pty,
// and the reservoir answers as the model with the same factors says it must.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "hydro/reservoir/reservoir.hpp"
#include "hydro/simtest/mega_sim.hpp"

namespace hydro::simtest {
namespace {

using nlohmann::json;

struct PlantCase {
  const char* name;
  std::vector<std::string> args;
  reservoir::Strengths strengths;
  double ph;
  const char* pump;  // what the test doses
  int pulse_ms;
};
void PrintTo(const PlantCase& c, std::ostream* os) { *os << c.name; }

class PlantOption : public ::testing::TestWithParam<PlantCase> {};

// The bulk right after the pulse must be what the model gives for the same
// factors and the same on-time: the options reach the reservoir, scaled as
// documented, and nothing else changes.
TEST_P(PlantOption, ReservoirRespondsAsTheScaledModel) {
  const auto& c = GetParam();
  auto args = c.args;
  args.insert(args.end(), {"--ph", std::to_string(c.ph), "--tds-ppm", "600", "--uptake-l-per-h", "0",
                           "--evaporation-l-per-h", "0"});
  MegaSim sim(MegaSimOptions().with_speed(0).with_args(args));
  BridgeClient mega(sim.pty_path());
  ASSERT_EQ(mega.command(std::string("PULSE ") + c.pump + " " + std::to_string(c.pulse_ms)).word(), "OK");
  (void)mega.wait_event("DONE");
  const auto s = sim.wait_for(1.0);
  const double on_ms = s["on_time_ms"][c.pump];
  ASSERT_NEAR(on_ms, c.pulse_ms, 2.0);

  const auto expected = [&](const reservoir::Strengths& strengths) {
    reservoir::ReservoirParams p = reservoir::with_strengths({}, strengths);
    p.uptake_l_per_h = 0.0;
    p.evaporation_l_per_h = 0.0;
    reservoir::Reservoir r(p, c.ph, 600.0, 20.0);
    const auto pump = std::string(c.pump) == "ph_up"     ? protocol::Channel::ph_up
                      : std::string(c.pump) == "ph_down" ? protocol::Channel::ph_down
                                                         : protocol::Channel::ab_mix;
    r.set_pump(pump, true);
    r.step(on_ms / 1000.0);
    r.set_pump(pump, false);
    return std::array{r.ph(), r.tds_ppm()};
  };
  const auto scaled = expected(c.strengths);
  const auto calibrated = expected({});
  EXPECT_NEAR(s["ph"].get<double>(), scaled[0], 0.005);
  EXPECT_NEAR(s["tds_ppm"].get<double>(), scaled[1], 0.5);
  // And the factor made a difference a controller would notice.
  const bool ab = std::string(c.pump) == "ab_mix";
  EXPECT_GT(ab ? std::abs(scaled[1] - calibrated[1]) : std::abs(scaled[0] - calibrated[0]), ab ? 20.0 : 0.1);
  EXPECT_EQ(s["strengths"],
            (json{{"buffer_scale", c.strengths.buffer_scale}, {"ph_up_strength", c.strengths.ph_up_strength},
                  {"ph_down_strength", c.strengths.ph_down_strength}, {"ab_strength", c.strengths.ab_strength}}));
}

INSTANTIATE_TEST_SUITE_P(
    Options, PlantOption,
    ::testing::Values(PlantCase{"hard_water", {"--buffer-scale", "3"}, {3, 1, 1, 1}, 4.5, "ph_up", 700},
                      PlantCase{"soft_water", {"--buffer-scale", "0.25"}, {0.25, 1, 1, 1}, 4.5, "ph_up", 300},
                      PlantCase{"weak_ph_up", {"--ph-up-strength", "0.5"}, {1, 0.5, 1, 1}, 4.5, "ph_up", 700},
                      PlantCase{"strong_ph_down", {"--ph-down-strength", "2"}, {1, 1, 2, 1}, 9.0, "ph_down", 800},
                      PlantCase{"strong_ab", {"--ab-strength", "2"}, {1, 1, 1, 2}, 6.0, "ab_mix", 2000},
                      PlantCase{"all_at_once",
                                {"--buffer-scale", "2", "--ph-up-strength", "1.5", "--ph-down-strength", "0.7",
                                 "--ab-strength", "0.5"},
                                {2, 1.5, 0.7, 0.5},
                                9.5,
                                "ph_down",
                                1500}),
    [](const ::testing::TestParamInfo<PlantCase>& i) { return std::string(i.param.name); });

// Runs mega-sim with these arguments to its end; exit status and what it printed.
std::pair<int, std::string> run_mega_sim(const std::string& args) {
  const std::string cmd = mega_sim_path() + " " + args + " </dev/null 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return {-1, "popen failed"};
  std::string out;
  std::array<char, 512> buf{};
  while (std::fgets(buf.data(), buf.size(), p) != nullptr) out += buf.data();
  const int status = ::pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

TEST(MegaSimPlantOptions, AreListedInHelp) {
  const auto [status, out] = run_mega_sim("--help");
  EXPECT_EQ(status, 0);
  for (const char* option : {"--buffer-scale X", "--ph-up-strength X", "--ph-down-strength X", "--ab-strength X",
                             "--crop-base-mmol-per-day X", "--supply-alkalinity-meq-l A", "--uptake-ratio R",
                             "--bottle-ml PUMP=ML", "--ph-offset-drift-per-day X", "--temperature-swing-c S"})
    EXPECT_NE(out.find(option), std::string::npos) << option;
}

TEST(MegaSimPlantOptions, BadValuesExitWithStatusTwoNamingTheOption) {
  const std::string base = "--elf " + firmware_elf() + " --pty /tmp/hydro-never-made ";
  for (const char* bad : {"--buffer-scale -1", "--buffer-scale 101", "--buffer-scale x", "--ph-up-strength 0",
                          "--ph-down-strength 1e9", "--ab-strength nan", "--ab-strength",
                          "--crop-base-mmol-per-day 20001", "--supply-alkalinity-meq-l -1", "--uptake-ratio 11",
                          "--bottle-ml ph_up", "--bottle-ml water=5", "--bottle-ml ph_up=-1",
                          "--ph-offset-drift-per-day 1001", "--temperature-swing-c 21"}) {
    const auto [status, out] = run_mega_sim(base + bad);
    EXPECT_EQ(status, 2) << bad << ": " << out;
    const std::string option = std::string(bad).substr(0, std::string(bad).find(' '));
    EXPECT_NE(out.find(option), std::string::npos) << bad << ": " << out;
  }
}

// A finite pH Up bottle runs dry through the real firmware's pulses: the
// state counts it down, then reads "empty" as the fault does, and
// refill_bottle brings it back to its size.
TEST(MegaSimGrow, BottleRunsDryAndRefills) {
  MegaSim sim(MegaSimOptions().with_speed(0).with_args({"--ph", "5.0", "--bottle-ml", "ph_up=20"}));
  BridgeClient mega(sim.pty_path());
  auto s = sim.control({{"cmd", "state"}});
  EXPECT_EQ(s["bottle_ml"]["ph_up"], 20.0);
  EXPECT_TRUE(s["bottle_ml"]["ph_down"].is_null()) << "no size: endless";
  ASSERT_EQ(mega.command("PULSE ph_up 180").word(), "OK");  // 10 mL at 55.6 mL/s
  (void)mega.wait_event("DONE");
  s = sim.wait_for(0.5);
  EXPECT_NEAR(s["bottle_ml"]["ph_up"].get<double>(), 10.0, 0.15);
  EXPECT_EQ(s["faults"]["bottles"]["ph_up"], "ok");
  ASSERT_EQ(mega.command("PULSE ph_up 500").word(), "OK");
  (void)mega.wait_event("DONE");
  s = sim.wait_for(0.5);
  EXPECT_EQ(s["bottle_ml"]["ph_up"], 0.0);
  EXPECT_NEAR(s["delivered_ml"]["ph_up"].get<double>(), 20.0, 1e-6) << "what the bottle held, no more";
  EXPECT_EQ(s["faults"]["bottles"]["ph_up"], "empty");
  s = sim.control({{"cmd", "refill_bottle"}, {"bottle", "ph_up"}});
  ASSERT_TRUE(s["ok"]) << s;
  EXPECT_EQ(s["bottle_ml"]["ph_up"], 20.0);
  EXPECT_EQ(s["faults"]["bottles"]["ph_up"], "ok");
  EXPECT_FALSE(sim.control({{"cmd", "refill_bottle"}, {"bottle", "water"}})["ok"]);
  EXPECT_FALSE(sim.control({{"cmd", "refill_bottle"}, {"bottle", "ph_up"}, {"ml", -1}})["ok"]);
}

// The crop's base flux, the drifting probe and the day/night temperature,
// all at stress-test rates, and a refill that puts the tank back.
TEST(MegaSimGrow, CropDriftsProbeAgesAndTheTankRefills) {
  MegaSim sim(MegaSimOptions().with_speed(0).with_args(
      {"--ph", "6.0", "--crop-base-mmol-per-day", "17280", "--ph-offset-drift-per-day", "864",
       "--temperature-swing-c", "4", "--temperature-c", "22", "--supply-alkalinity-meq-l", "2",
       "--uptake-l-per-h", "0", "--evaporation-l-per-h", "0"}));
  // 17280 mmol/day is 0.2 mmol/s: 30 s adds 6 mmol of base to 20 L.
  const auto before = sim.control({{"cmd", "state"}});
  EXPECT_NEAR(before["ph"].get<double>(), 6.0, 1e-3) << "--ph at the water's temperature";
  const auto s = sim.wait_for(30.0);
  EXPECT_GT(s["ph"].get<double>(), 6.05) << "nitrate drift raises the pH";
  // The reading drifts 864 pH/day = 0.01 pH/s past the water: 0.3 pH in 30 s, at 3.5 pH per volt.
  const double mv_for_ph = 1000.0 / 3.5;
  const double water_mv = mv_for_ph * s["probe"]["ph"].get<double>();
  EXPECT_NEAR(s["sensors"]["ph_mv"].get<double>() - water_mv, 0.3 * mv_for_ph, 0.05 * mv_for_ph);
  const double t_s = s["sim_time_s"].get<double>();
  EXPECT_NEAR(s["temperature_c"].get<double>(), 22.0 + 4.0 * std::sin(2 * M_PI * (t_s / 3600 - 3) / 24), 0.01);
  const auto r = sim.control({{"cmd", "refill_tank"}, {"ph", 6.5}});
  ASSERT_TRUE(r["ok"]) << r;
  EXPECT_NEAR(r["ph"].get<double>(), 6.5, 1e-6);
  EXPECT_NEAR(r["tds_ppm"].get<double>(), 1000.0, 1e-6) << "the start's TDS (--tds-ppm default)";
  EXPECT_FALSE(sim.control({{"cmd", "refill_tank"}, {"volume_l", 99}})["ok"]);
  EXPECT_FALSE(sim.control({{"cmd", "refill_tank"}, {"colour", "blue"}})["ok"]);
}

}  // namespace
}  // namespace hydro::simtest
