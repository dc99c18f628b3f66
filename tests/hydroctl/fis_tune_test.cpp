// `hydroctl fis tune`'s pure core (daemon/hydroctl/src/tune_fit.hpp): cycles
// cut from history rows, the plant fitted to synthetic doses of a known
// reservoir, the tuned plain FIS on it, and the errors.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>

#include "demo_timing.hpp"
#include "hydro/cli/fis_cmd.hpp"
#include "hydro/common/config_reader.hpp"
#include "hydro/config/hydrod.hpp"
#include "tune_fit.hpp"

namespace {

using namespace hydro::tune;
using hydro::reservoir::Strengths;
using nlohmann::json;

const std::string kShipped = std::string(HYDRO_SOURCE_DIR) + "/config/hydroctl.json";

// Dose cycles on a known plant: the model itself says what each did.
std::vector<Observation> synthetic(const Strengths& s, int n, std::uint64_t seed, double noise_ph = 0.0) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> ph(3.0, 10.5), ms(150.0, 2000.0), tds(300.0, 1300.0);
  std::normal_distribution<double> noise(0.0, noise_ph > 0 ? noise_ph : 1.0);
  std::vector<Observation> out;
  for (int i = 0; i < n; ++i) {
    Observation o;
    o.ph_before = ph(rng);
    o.tds_before_ppm = tds(rng);
    (o.ph_before < 6 ? o.ph_up_ms : o.ph_down_ms) = std::round(ms(rng));
    if (i % 3 == 0) o.ab_mix_ms = std::round(ms(rng) * 2);
    const auto p = predict(s, o);
    o.ph_after = p.ph + (noise_ph > 0 ? noise(rng) : 0.0);
    o.tds_after_ppm = p.tds_ppm;
    out.push_back(o);
  }
  return out;
}

struct KnownPlant {
  const char* name;
  Strengths strengths;
};

class FitRecoversAKnownPlant : public ::testing::TestWithParam<KnownPlant> {};

TEST_P(FitRecoversAKnownPlant, FromSyntheticDoses) {
  const Strengths truth = GetParam().strengths;
  const FittedPlant p = fit_plant(synthetic(truth, 16, 3));
  EXPECT_NEAR(p.strengths.buffer_scale / truth.buffer_scale, 1.0, 0.05);
  EXPECT_NEAR(p.strengths.ph_up_strength / truth.ph_up_strength, 1.0, 0.05);
  EXPECT_NEAR(p.strengths.ph_down_strength / truth.ph_down_strength, 1.0, 0.05);
  EXPECT_NEAR(p.strengths.ab_strength / truth.ab_strength, 1.0, 0.02);
  EXPECT_LT(p.rms_ph, 0.01);
  EXPECT_EQ(p.ph_up_cycles + p.ph_down_cycles, 16);
}

INSTANTIATE_TEST_SUITE_P(Plants, FitRecoversAKnownPlant,
                         ::testing::Values(KnownPlant{"calibrated", {}}, KnownPlant{"soft", {0.4, 1.0, 1.0, 1.0}},
                                           KnownPlant{"hard_strong_up", {2.5, 1.8, 0.6, 1.4}},
                                           KnownPlant{"weak_up_strong_down", {0.8, 0.5, 2.0, 0.7}}),
                         [](const auto& p) { return std::string(p.param.name); });

TEST(FitPlant, NoisyReadingsStillPredictTheResponse) {
  const Strengths truth{0.5, 1.5, 0.8, 1.0};
  const FittedPlant p = fit_plant(synthetic(truth, 20, 5, 0.02));
  // What matters for tuning: the fitted plant answers doses as the true one does.
  for (const auto& o : synthetic(truth, 10, 99))
    EXPECT_NEAR(predict(p.strengths, o).ph, o.ph_after, 0.15) << o.ph_before << " " << o.ph_up_ms << " " << o.ph_down_ms;
}

TEST(FitPlant, TooFewDosesIsAnErrorSayingHowMany) {
  auto one = synthetic({}, 1, 1);
  try {
    fit_plant(one);
    FAIL() << "expected TuneError";
  } catch (const TuneError& e) {
    EXPECT_NE(std::string(e.what()).find("has 1 dose cycle(s)"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("at least 2"), std::string::npos) << e.what();
  }
  EXPECT_THROW(fit_plant({}), TuneError);
}

TEST(FitPlant, ABottleNeverDosedKeepsTheCalibration) {
  std::vector<Observation> up_only;
  for (const auto& o : synthetic({1.0, 1.7, 0.5, 1.0}, 20, 4))
    if (o.ph_up_ms > 0) up_only.push_back(o);
  const FittedPlant p = fit_plant(up_only);
  EXPECT_EQ(p.ph_down_cycles, 0);
  EXPECT_EQ(p.strengths.ph_down_strength, 1.0);
  EXPECT_NEAR(p.strengths.ph_up_strength, 1.7, 0.1);
}

TEST(Observations, CyclesFromHistoryRows) {
  // 1 s readings; a cycle of pH Up + AB at t = 100 s, mixing 10 s; a second
  // cycle at 130 s; an interrupted dose at 200 s; a water fill at 260 s.
  std::vector<Reading> readings;
  for (int t = 0; t <= 320; ++t) {
    const double ph = t < 100 ? 4.0 : t < 130 ? 5.0 : 5.8;
    const double tds = t < 100 ? 800.0 : 1100.0;
    readings.push_back({t * 1000LL, ph, tds, 19.5});
  }
  const std::vector<Dose> doses = {
      {"ph_up", 700, true, 100'000, 100'700},   {"ab_mix", 2000, true, 101'000, 103'000},
      {"ph_up", 300, true, 130'000, 130'300},   {"ph_up", 500, false, 200'000, 200'200},
      {"water", 5000, true, 260'000, 265'000},
  };
  const auto obs = observations(readings, doses, 10.0, 20.0);
  ASSERT_EQ(obs.size(), 2u);
  EXPECT_EQ(obs[0].ph_up_ms, 700);
  EXPECT_EQ(obs[0].ab_mix_ms, 2000);
  EXPECT_DOUBLE_EQ(obs[0].ph_before, 4.0);
  EXPECT_DOUBLE_EQ(obs[0].ph_after, 5.0);
  EXPECT_DOUBLE_EQ(obs[0].tds_after_ppm, 1100.0);
  EXPECT_DOUBLE_EQ(obs[0].volume_l, 19.5);
  EXPECT_EQ(obs[1].ph_up_ms, 300);
  EXPECT_DOUBLE_EQ(obs[1].ph_before, 5.0);
  EXPECT_DOUBLE_EQ(obs[1].ph_after, 5.8);
}

hydro::app::HydrodConfig shipped_config() {
  hydro::config::Issues issues;
  auto c = hydro::app::parse_config_file(kShipped, issues);
  if (!c) throw std::runtime_error("config/hydroctl.json does not parse");
  return *c;
}

// On a soft-water plant the shipped FIS without the adaptive layer crosses
// the band (issue 8); tuned on that plant it must not, and never do worse.
TEST(TuneFis, TunedPlainFisNeverCrossesTheBandOnTheFittedPlant) {
  const auto cfg = shipped_config();
  const FittedPlant plant = fit_plant(synthetic({0.4, 1.0, 1.0, 1.0}, 16, 3));
  const json fis = hydro::config::load_json_file(kShipped).at("fis");
  const TuneResult r = tune_fis(cfg, fis, plant);
  EXPECT_GT(r.before.overshoot_runs, 0) << "the untuned plain FIS should cross the band on soft water";
  EXPECT_EQ(r.after.overshoot_runs, 0);
  EXPECT_EQ(r.after.reversal_runs, 0);
  EXPECT_EQ(r.after.in_band, r.after.runs);
  ASSERT_EQ(r.outputs.size(), 2u);
  for (const auto& o : r.outputs) {
    EXPECT_TRUE(o.tuned) << o.output;
    EXPECT_EQ(o.knots_before, (std::vector<double>{300, 1800, 3000})) << o.output;
    EXPECT_NE(o.knots_after, o.knots_before) << o.output;
  }
  // The tuned section is a valid FIS for hydrod.
  hydro::config::Issues issues;
  EXPECT_TRUE(hydro::fis::parse_dosing_fis(&r.fis, "fis", issues)) << r.fis.dump();
  // And it is deterministic and does no worse than evaluate() says.
  const Figures again = evaluate(cfg, r.fis, plant);
  EXPECT_EQ(again.cycles_total, r.after.cycles_total);
  EXPECT_EQ(again.overshoot_runs, 0);
}

// The plants `fis tune` fitted from the soft-water history of
// FisTuneEndToEnd.TunesFromARealHistory in repeated runs (the fit moves with
// the probe's noise). On each, the tuned FIS must do no worse than the
// shipped one on any count: a FIS that ends in band less often but reverses
// less is not "tuned". Before the tuner held each count to the shipped
// FIS's, buffers 0.49 with pH Up 0.98 gave up a run in band (10 -> 9) for
// fewer reversals, and the end-to-end test failed on it.
TEST(TuneFis, TheTunedFisIsNoWorseOnAnyCount) {
  hydro::config::Issues issues;
  json root = hydro::apptest::shipped_at_demo_timing();
  root["serial"] = {{"port", "/dev/ttyACM0"}};  // what the rig adds; the tuner opens nothing
  const auto cfg = hydro::app::parse_config(root, issues);
  ASSERT_TRUE(cfg) << issues.errors().front().str();
  const json& fis = root.at("fis");
  for (const auto& [buffers, ph_up] : {std::pair{0.46, 0.94}, {0.49, 0.98}, {0.53, 1.04}}) {
    FittedPlant plant;
    plant.strengths.buffer_scale = buffers;
    plant.strengths.ph_up_strength = ph_up;
    plant.ph_up_cycles = 2;
    const TuneResult r = tune_fis(*cfg, fis, plant);
    const std::string where =
        "buffers " + std::to_string(buffers) + ", pH Up " + std::to_string(ph_up);
    EXPECT_GE(r.after.in_band, r.before.in_band) << where;
    EXPECT_LE(r.after.reversal_runs, r.before.reversal_runs) << where;
    EXPECT_LE(r.after.overshoot_runs, r.before.overshoot_runs) << where;
    if (r.after.in_band == r.before.in_band && r.after.reversal_runs == r.before.reversal_runs &&
        r.after.overshoot_runs == r.before.overshoot_runs) {
      EXPECT_LE(r.after.cycles_total, r.before.cycles_total) << where;
    }
    std::cout << where << ": in band " << r.before.in_band << " -> " << r.after.in_band
              << ", reversals " << r.before.reversal_runs << " -> " << r.after.reversal_runs
              << ", crossings " << r.before.overshoot_runs << " -> " << r.after.overshoot_runs
              << ", cycles " << r.before.cycles_total << " -> " << r.after.cycles_total << "\n";
  }
}

TEST(TuneFis, AFisWithoutThePhOutputIsAnError) {
  const auto cfg = shipped_config();
  const FittedPlant plant = fit_plant(synthetic({}, 6, 3));
  json fis = hydro::config::load_json_file(kShipped).at("fis");
  fis["outputs"][0]["name"] = "other";
  EXPECT_THROW(tune_fis(cfg, fis, plant), TuneError);
}

// The command's own errors, through hydroctl's entry point: usage, a missing
// database, a config that does not validate (each names what is wrong).
struct CliRun {
  int code;
  std::string out, err;
};
CliRun fis_cli(const std::vector<std::string>& args) {
  std::istringstream in;
  std::ostringstream out, err;
  const int code = hydro::fis::cli_main(args, in, out, err);
  return {code, out.str(), err.str()};
}

TEST(FisTuneCli, Errors) {
  const CliRun usage = fis_cli({"tune", "--config", kShipped});
  EXPECT_EQ(usage.code, 2);
  EXPECT_NE(usage.err.find("tune needs --history DB"), std::string::npos) << usage.err;
  const std::string none = ::testing::TempDir() + "/no-such-history.sqlite";
  const CliRun missing = fis_cli({"tune", "--history", none, "--config", kShipped});
  EXPECT_EQ(missing.code, 1);
  EXPECT_NE(missing.err.find(none), std::string::npos) << missing.err;
  const std::string bad = ::testing::TempDir() + "/bad-tune-config.json";
  std::ofstream(bad) << R"({"control": {"ph_min": "low"}})";
  const CliRun bad_config = fis_cli({"tune", "--history", none, "--config", bad});
  EXPECT_EQ(bad_config.code, 1);
  EXPECT_NE(bad_config.err.find("control.ph_min"), std::string::npos) << bad_config.err;
  const CliRun help = fis_cli({"tune", "--help"});
  EXPECT_EQ(help.code, 0);
  EXPECT_NE(help.out.find("tune --history DB [--config FILE] [--out FILE]"), std::string::npos);
}

}  // namespace
