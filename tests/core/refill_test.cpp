// A refill changes the water, not the bottles: what the doses showed of the
// bottles' strengths survives `tune reset --refill`, what they showed of the
// buffer becomes a prior for the new water (docs/control.md, "Reset").
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "rig.hpp"

namespace hydro::core {
namespace {

using namespace hydro::core::testing;

// A dose on a reservoir `times_prior` times as hard to move as the typical
// one (the prior): it took that multiple of the prior's median ms for the move.
DoseObservation synthetic(Pump pump, double before, double after, double times_prior) {
  const double out_of_reach = pump == Pump::ph_down ? 0.0 : pump == Pump::ph_up ? 14.0 : 5000.0;
  const auto median = PumpResponse(pump, {}, {}).shape(before, after, out_of_reach, 20).pulse_ms;
  return {before, after, static_cast<int>(std::lround(median * times_prior)), 20, kStartWall};
}

ResponseState first_tank() {
  ResponseState st;
  for (auto [from, to] : {std::pair{4.5, 5.1}, {5.1, 5.9}, {4.0, 4.8}})
    st.doses[index(Pump::ph_up)].push_back(synthetic(Pump::ph_up, from, to, 2.0));
  st.doses[index(Pump::ph_down)].push_back(synthetic(Pump::ph_down, 7.5, 6.2, 2.0));
  for (auto [from, to] : {std::pair{110.0, 500.0}, {500.0, 1150.0}})
    st.doses[index(Pump::ab_mix)].push_back(synthetic(Pump::ab_mix, from, to, 0.5));
  return st;
}

TEST(Refill, AbMixKeepsAllItLearned) {
  // ppm per ms per litre is the bottle's and the pump's, not the water's.
  const auto learned = first_tank();
  auto refilled = learned;
  forget_tank(refilled);
  const auto a = PumpResponse(Pump::ab_mix, learned, {}).summary(300, 20);
  const auto b = PumpResponse(Pump::ab_mix, refilled, {}).summary(300, 20);
  EXPECT_EQ(b.doses, 2);
  EXPECT_DOUBLE_EQ(a.per_ms, b.per_ms);
  EXPECT_DOUBLE_EQ(a.uncertainty_pct, b.uncertainty_pct);
  // So the first AB dose of the new tank lands in the band from 110 ppm,
  // which a fresh model cannot risk (the far edge, 1400 ppm, is for good).
  const PumpResponse ab(Pump::ab_mix, refilled, {});
  const auto s = ab.shape(110, 1225, 1390, 20);
  const auto d = ab.predict(110, s.pulse_ms, 20);
  EXPECT_GE(d.predicted, 1150);
  EXPECT_GE(d.low, 1000);
  EXPECT_LE(d.high, 1400);
  const PumpResponse fresh(Pump::ab_mix, {}, {});
  EXPECT_LT(fresh.predict(110, fresh.shape(110, 1225, 1390, 20).pulse_ms, 20).predicted, 1050);
}

TEST(Refill, PhKeepsTheBottleAndTheBufferBecomesAPrior) {
  const auto learned = first_tank();
  auto refilled = learned;
  forget_tank(refilled);
  for (Pump p : {Pump::ph_up, Pump::ph_down})
    for (const auto& o : refilled.doses[index(p)]) EXPECT_TRUE(o.previous_tank);
  const double fresh = PumpResponse(Pump::ph_up, {}, {}).summary(5.0, 20).uncertainty_pct;
  const double kept = PumpResponse(Pump::ph_up, learned, {}).summary(5.0, 20).uncertainty_pct;
  const double after = PumpResponse(Pump::ph_up, refilled, {}).summary(5.0, 20).uncertainty_pct;
  EXPECT_GT(after, kept) << "the new water's buffer is not known as well";
  EXPECT_LT(after, 0.6 * fresh) << "but far better than from nothing";
  // The first dose of the new tank: bolder than a fresh one, still inside.
  auto first_dose = [](const ResponseState& st) {
    const PumpResponse m(Pump::ph_up, st, {});
    return m.predict(4.54, m.shape(4.54, 6.0, 6.35, 20).pulse_ms, 20);
  };
  const auto f = first_dose({}), r = first_dose(refilled);
  EXPECT_GT(r.predicted, f.predicted + 0.3);
  EXPECT_GE(r.predicted, 5.5);
  EXPECT_LE(r.high, 6.5);
  // A refill twice over is the same as once (all of it is "before").
  auto twice = refilled;
  forget_tank(twice);
  EXPECT_DOUBLE_EQ(PumpResponse(Pump::ph_up, twice, {}).summary(5.0, 20).per_ms,
                   PumpResponse(Pump::ph_up, refilled, {}).summary(5.0, 20).per_ms);
}

TEST(Refill, ControllerKeepsTheBottlesOnARefillOnly) {
  ControllerConfig cfg = test_config();
  cfg.control.adaptive = true;
  PersistentState ps;
  ps.response = first_tank();
  Rig r(cfg, ps);
  r.start();
  EXPECT_FALSE(r.c.reset_response(r.now, Pump::ph_up, "tank refilled", true).ok) << "every pump";
  const auto rev = r.c.persistent_revision();
  auto res = r.c.reset_response(r.now, std::nullopt, "tank refilled", true);
  ASSERT_TRUE(res.ok) << res.error;
  EXPECT_GT(r.c.persistent_revision(), rev) << "stored at once";
  r.handle(res.actions);
  EXPECT_NE(r.events.back().detail.find("bottle strengths kept"), std::string::npos) << r.events.back().detail;
  const auto& kept = r.c.persistent().response;
  EXPECT_EQ(kept.doses[index(Pump::ph_up)].size(), 3u);
  EXPECT_TRUE(kept.doses[index(Pump::ph_up)].front().previous_tank);
  EXPECT_FALSE(kept.doses[index(Pump::ab_mix)].front().previous_tank);
  EXPECT_EQ(r.c.status(r.now).response[index(Pump::ab_mix)].doses, 2);
  // A new bottle forgets that pump, refill or not.
  ASSERT_TRUE(r.c.reset_response(r.now, Pump::ab_mix, "bottle swapped").ok);
  EXPECT_TRUE(r.c.persistent().response.doses[index(Pump::ab_mix)].empty());
  EXPECT_EQ(r.c.persistent().response.doses[index(Pump::ph_up)].size(), 3u);
}

TEST(Refill, TheNewWatersJumpIsNoSensorFault) {
  ControllerConfig cfg = test_config();
  cfg.control.adaptive = true;
  // The grower refills, then says so: the jump is the new water.
  Rig r(cfg);
  r.start();
  r.run_s(120);
  // The probes go from the old water into the new one at once.
  r.plant.ph = 7.0;
  r.plant.tds_ppm = 500;
  r.plant.probe_ph = 7.0;
  r.plant.probe_tds = 500;
  r.handle(r.c.reset_response(r.now, std::nullopt, "tank refilled", true).actions);
  r.run_s(120);
  for (const auto& a : r.raised) ADD_FAILURE() << a.code << ": " << a.message;
  EXPECT_TRUE(r.c.status(r.now).tds_ppm.has_value());
}

TEST(Refill, PersistedWithEachDose) {
  PersistentState s;
  s.response = first_tank();
  forget_tank(s.response);
  const auto j = to_json(s);
  EXPECT_EQ(j["response"]["ph_up"][0]["previous_tank"], true);
  EXPECT_EQ(j["response"]["ab_mix"][0]["previous_tank"], false);
  const auto back = persistent_state_from_json(nlohmann::json::parse(j.dump()));
  EXPECT_EQ(to_json(back), j);
  // A state written before refills kept the bottles: the current tank.
  auto old = j;
  old["response"]["ph_up"][0].erase("previous_tank");
  EXPECT_FALSE(persistent_state_from_json(old).response.doses[index(Pump::ph_up)][0].previous_tank);
  auto bad = j;
  bad["response"]["ph_up"][0]["previous_tank"] = "yes";
  try {
    (void)persistent_state_from_json(bad);
    ADD_FAILURE() << "accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("response.ph_up[0].previous_tank"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace hydro::core
