// Probe health in the core: the Nernst slope, the judgement of a pH dose's
// response against what was learned, and probe_suspect holding both pH
// pumps until acknowledged.
#include <gtest/gtest.h>

#include "hydro/core/probe_health.hpp"
#include "rig.hpp"

namespace hydro::core {
namespace {

using testing::Rig;
using testing::test_config;

TEST(ProbeHealth, NernstSlopeFollowsTemperature) {
  struct Case { double c, mv; };
  for (const auto& k : {Case{25, 59.16}, Case{0, 54.20}, Case{37, 61.54}, Case{50, 64.12}})
    EXPECT_NEAR(nernst_mv_per_ph(k.c), k.mv, 0.01) << k.c;
}

TEST(ProbeHealth, WhichResponsesAreImplausible) {
  struct Case { double before, after; int sign; double far; bool implausible; };
  const Case cases[] = {
      {7.5, 6.8, -1, 6.2, false},  // pH Down, fell as expected
      {7.5, 7.6, -1, 6.2, false},  // hardly moved: no_effect's business, not the probe's
      {7.5, 7.9, -1, 6.2, true},   // rose 0.4 against a pH Down dose
      {7.5, 5.8, -1, 6.2, true},   // 0.4 beyond the far bound
      {7.5, 6.0, -1, 6.2, false},  // 0.2 beyond: within the margin
      {5.0, 5.6, 1, 6.0, false},   // pH Up
      {5.0, 4.6, 1, 6.0, true},
      {5.0, 6.4, 1, 6.0, true},
  };
  for (const auto& c : cases)
    EXPECT_EQ(implausible_ph_response(c.before, c.after, c.sign, c.far, 0.3).has_value(), c.implausible)
        << c.before << " -> " << c.after;
}

TEST(ProbeHealth, ConfigKeysAndDefaults) {
  hydro::config::Issues issues;
  const nlohmann::json root = {{"probe_health", {{"worn_below_pct", 90}, {"calibration_due_days", 14}}}};
  hydro::config::ObjectReader r(&root, "", issues);
  const auto c = read_probe_health(r.object("probe_health"));
  EXPECT_TRUE(issues.ok());
  EXPECT_DOUBLE_EQ(c.worn_below_pct, 90);
  EXPECT_DOUBLE_EQ(c.calibration_due_days, 14);
  EXPECT_TRUE(c.suspect_check);
  EXPECT_DOUBLE_EQ(c.suspect_min_ph, 0.3);
  const nlohmann::json bad = {{"probe_health", {{"worn_below_pct", 120}, {"suspect", true}}}};
  hydro::config::Issues bad_issues;
  hydro::config::ObjectReader br(&bad, "", bad_issues);
  read_probe_health(br.object("probe_health"));
  EXPECT_EQ(bad_issues.errors().size(), 2u);
}

// The probe reads the dose right on a healthy rack: no alarm.
TEST(ProbeHealth, AHealthyProbeRaisesNothing) {
  Rig r;
  r.plant.ph = 7.5;
  r.start();
  r.run_s(1800);
  EXPECT_FALSE(r.pulses_of(Pump::ph_down).empty());
  EXPECT_FALSE(r.alarm_raised(std::string(kProbeSuspect)));
}

// A probe that drifts up while a pH Down dose mixes: the response runs
// against the dose, probe_suspect holds pH Up and pH Down (not AB mix)
// until acknowledged, and the dose is not learned.
TEST(ProbeHealth, AResponseAgainstTheDoseHoldsPhDosingUntilAcked) {
  Rig r;
  r.plant.ph = 7.5;
  r.start();
  ASSERT_TRUE(r.run_until([&] { return !r.pulses_of(Pump::ph_down).empty(); }, 600));
  r.run_s(3);
  r.plant.ph += 1.5;  // the reading climbs instead of falling
  ASSERT_TRUE(r.run_until([&] { return r.alarm_raised(std::string(kProbeSuspect)); }, 600));
  const auto s = r.c.status(r.now);
  EXPECT_TRUE(s.pumps[index(Pump::ph_up)].locked_out);
  EXPECT_TRUE(s.pumps[index(Pump::ph_down)].locked_out);
  EXPECT_FALSE(s.pumps[index(Pump::ab_mix)].locked_out);
  EXPECT_TRUE(r.c.persistent().response.doses[index(Pump::ph_down)].empty());
  EXPECT_EQ(r.c.persistent().no_effect[index(Pump::ph_down)], 0);
  const auto pulses = r.pulses_of(Pump::ph_down).size();
  r.run_s(1200);
  EXPECT_EQ(r.pulses_of(Pump::ph_down).size(), pulses) << "no pH dose while probe_suspect is open";
  EXPECT_FALSE(r.c.manual_dose(r.now, Pump::ph_down, 200).ok);
  const auto id = r.open_alarm(std::string(kProbeSuspect));
  ASSERT_TRUE(id);
  r.handle(r.c.ack_alarm(r.now, *id).actions);
  EXPECT_FALSE(r.open_alarm(std::string(kProbeSuspect)));
  ASSERT_TRUE(r.run_until([&] { return r.pulses_of(Pump::ph_down).size() > pulses; }, 600));
}

TEST(ProbeHealth, AppAlarmsRaiseAndClearByCode) {
  Rig r;
  r.start();
  auto res = r.c.set_app_alarm(r.now, kProbeWorn, "slope 80 %");
  r.handle(res.actions);
  EXPECT_TRUE(r.alarm_raised(std::string(kProbeWorn)));
  EXPECT_TRUE(r.open_alarm(std::string(kProbeWorn)));
  EXPECT_TRUE(r.c.set_app_alarm(r.now, kProbeWorn, "again").actions.empty());  // once per code
  r.handle(r.c.set_app_alarm(r.now, kProbeWorn, std::nullopt).actions);
  EXPECT_FALSE(r.open_alarm(std::string(kProbeWorn)));
  EXPECT_FALSE(r.c.status(r.now).pumps[index(Pump::ph_up)].locked_out);
}

}  // namespace
}  // namespace hydro::core
