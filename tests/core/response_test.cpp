// The learned response model on synthetic doses: it learns, its uncertainty
// shrinks with evidence, it refuses doses that could cross the band, it is
// persisted with strict validation and reset on demand.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "rig.hpp"

namespace hydro::core {
namespace {

using namespace hydro::core::testing;

// A dose on a reservoir `times_prior` times as hard to move as the typical
// one (the prior): it took that multiple of the prior's median ms for the move.
DoseObservation synthetic(Pump pump, double before, double after, double times_prior) {
  const double out_of_reach = pump == Pump::ph_down ? 0.0 : 14.0;
  const auto median = PumpResponse(pump, {}, {}).shape(before, after, out_of_reach, 20).pulse_ms;
  return {before, after, static_cast<int>(std::lround(median * times_prior)), 20, kStartWall};
}

// The dose the model plans and its prediction.
ShapedDose plan(const PumpResponse& m, double from, double target, double far, double volume_l) {
  const auto s = m.shape(from, target, far, volume_l);
  auto d = m.predict(from, s.pulse_ms, volume_l);
  d.far_edge_limited = s.far_edge_limited;
  return d;
}

TEST(Response, NothingLearnedIsConservativeAndWide) {
  const PumpResponse up(Pump::ph_up, {}, ResponsePrior{});
  EXPECT_EQ(up.doses(), 0);
  const auto d = plan(up, 4.54, 6.0, 6.45, 20);
  EXPECT_TRUE(d.far_edge_limited) << "the first dose is held back from the far edge";
  EXPECT_LT(d.predicted, 6.0) << "and does not aim at the centre";
  EXPECT_LE(d.high, 6.5) << "its 97.5 % prediction stays inside the band";
  EXPECT_GT(d.pulse_ms, 50);
  EXPECT_GT(up.summary(5.0, 20).uncertainty_pct, 30);
}

// far_edge_risk is the chance of crossing the far edge a dose may take: the
// model's own crossing probability for the dose it sends is that chance (to
// the grid's resolution), and a bolder risk sends more.
TEST(Response, TheFarEdgeRiskIsTheCrossingChanceOfTheDoseSent) {
  const PumpResponse up(Pump::ph_up, {}, ResponsePrior{});
  double previous_ms = 0;
  for (const double risk : {0.005, kFarEdgeRisk, 0.1}) {
    SCOPED_TRACE(risk);
    const auto s = up.shape(4.54, 6.0, 6.35, 20, risk);
    ASSERT_TRUE(s.far_edge_limited);
    EXPECT_NEAR(up.crossing_risk(4.54, s.pulse_ms + 1, 6.35, 20), risk, 0.3 * risk);
    EXPECT_GT(s.pulse_ms, previous_ms);
    previous_ms = s.pulse_ms;
  }
}

TEST(Response, LearnsFromSyntheticDosesAndGetsSure) {
  // A reservoir twice as hard to move as the prior: every dose took 2x the
  // prior's median.
  ResponseState st;
  const double before_pct = PumpResponse(Pump::ph_up, st, {}).summary(5.0, 20).uncertainty_pct;
  st.doses[index(Pump::ph_up)].push_back(synthetic(Pump::ph_up, 4.5, 5.1, 2.0));
  const PumpResponse one(Pump::ph_up, st, {});
  st.doses[index(Pump::ph_up)].push_back(synthetic(Pump::ph_up, 5.1, 5.9, 2.0));
  st.doses[index(Pump::ph_up)].push_back(synthetic(Pump::ph_up, 4.0, 4.8, 2.0));
  const PumpResponse three(Pump::ph_up, st, {});
  EXPECT_EQ(three.doses(), 3);
  const double prior_gain = PumpResponse(Pump::ph_up, {}, {}).summary(5.0, 20).per_ms;
  EXPECT_NEAR(three.summary(5.0, 20).per_ms / prior_gain, 0.5, 0.1);
  EXPECT_LT(one.summary(5.0, 20).uncertainty_pct, before_pct);
  EXPECT_LT(three.summary(5.0, 20).uncertainty_pct, one.summary(5.0, 20).uncertainty_pct);
  EXPECT_LT(three.summary(5.0, 20).uncertainty_pct, 15);
  // Learned: the dose aims at the centre and lands there.
  const auto d = plan(three, 5.0, 6.0, 6.45, 20);
  EXPECT_NEAR(d.predicted, 6.0, 0.05);
  EXPECT_LT(d.high - d.low, 0.6);
  // The same pH Up reservoir in twice the volume needs twice the dose.
  EXPECT_NEAR(three.shape(5.0, 6.0, 6.45, 40).pulse_ms / d.pulse_ms, 2.0, 0.05);
}

// Forgetting (docs/control.md, "Drift"): the doses' evidence fades with
// their age and the litres topped up since, widening the model back towards
// one dose's worth, never past it, and never moving its median.
TEST(Response, OldDosesAndTopUpsWidenTheModelButKeepItsCentre) {
  ResponseState st;
  st.doses[index(Pump::ph_up)] = {synthetic(Pump::ph_up, 4.5, 5.1, 2.0), synthetic(Pump::ph_up, 5.1, 5.9, 2.0),
                                  synthetic(Pump::ph_up, 4.0, 4.8, 2.0)};
  auto at = [&](double days, double water_l) {
    ResponsePrior p;
    p.forgetting = {kStartWall + static_cast<std::int64_t>(days * 86'400'000), 7.0, water_l, 20.0};
    return PumpResponse(Pump::ph_up, st, p).summary(5.0, 20);
  };
  const auto fresh = at(0, 0), days3 = at(3, 0), week = at(7, 0), month = at(30, 0), topped = at(0, 20);
  const auto never = PumpResponse(Pump::ph_up, st, {}).summary(5.0, 20);
  EXPECT_DOUBLE_EQ(fresh.uncertainty_pct, never.uncertainty_pct) << "no time has passed";
  EXPECT_GT(days3.uncertainty_pct, fresh.uncertainty_pct);
  EXPECT_GT(month.uncertainty_pct, days3.uncertainty_pct);
  EXPECT_NEAR(topped.uncertainty_pct, week.uncertainty_pct, 1e-9) << "a tank volume of top-ups weighs as a memory";
  st.doses[index(Pump::ph_up)].resize(1);
  const auto one_dose = PumpResponse(Pump::ph_up, st, {}).summary(5.0, 20);
  EXPECT_NEAR(month.uncertainty_pct, one_dose.uncertainty_pct, 0.5 * one_dose.uncertainty_pct)
      << "a month forgets down to about one dose's worth";
  const double prior_gain = PumpResponse(Pump::ph_up, {}, {}).summary(5.0, 20).per_ms;
  EXPECT_NEAR(month.per_ms / prior_gain, 0.5, 0.15) << "and still knows the reservoir is twice as hard to move";
}

// A bottle the grower states (dosing.pumps.<pump>.bottle) centres that
// pump's prior on it: a typical AB bottle stated to +-20 % lets the first
// dose go further, still short of the far edge; a bottle stated twice as
// strong halves the dose. pH pumps keep the unknown buffer.
TEST(Response, AStatedBottleCentresThePriorOnIt) {
  ResponsePrior stated;
  stated.bottle[index(Pump::ab_mix)] = KnownBottle{0, 86'800, 1.2};
  stated.bottle[index(Pump::ph_up)] = KnownBottle{1.053, 0, 1.2};
  const PumpResponse ab_unknown(Pump::ab_mix, {}, {}), ab_stated(Pump::ab_mix, {}, stated);
  const auto u = plan(ab_unknown, 110, 1225, 1390, 20), k = plan(ab_stated, 110, 1225, 1390, 20);
  EXPECT_GT(k.pulse_ms, 1.5 * u.pulse_ms);
  EXPECT_GT(k.predicted, 1050) << "one AB dose from 110 ppm reaches the band (Table II exp. 1)";
  EXPECT_LE(k.high, 1400);
  EXPECT_LT(ab_stated.summary(500, 20).uncertainty_pct, 0.5 * ab_unknown.summary(500, 20).uncertainty_pct);
  // The stated strength is where the prior sits.
  ResponsePrior twice;
  twice.bottle[index(Pump::ab_mix)] = KnownBottle{0, 2 * 86'800, 1.2};
  EXPECT_NEAR(PumpResponse(Pump::ab_mix, {}, twice).summary(500, 20).per_ms /
                  ab_stated.summary(500, 20).per_ms, 2.0, 0.05);
  // pH: the bottle is known, the buffer is not: a bolder first dose, still
  // held back from the far edge and inside the band at 97.5 %.
  const auto pu = plan(PumpResponse(Pump::ph_up, {}, {}), 3.0, 6.0, 6.35, 20);
  const auto pk = plan(PumpResponse(Pump::ph_up, {}, stated), 3.0, 6.0, 6.35, 20);
  EXPECT_GT(pk.pulse_ms, 1.3 * pu.pulse_ms);
  EXPECT_TRUE(pk.far_edge_limited);
  EXPECT_LE(pk.high, 6.5);
}

// A stated bottle is a prior, not a fact: eight doses that show it 30 %
// weaker than stated (4 sigma of a x1.2 spread) win.
TEST(Response, DosesOverruleAWrongStatedBottle) {
  ResponsePrior stated;
  stated.bottle[index(Pump::ab_mix)] = KnownBottle{0, 86'800, 1.2};
  ResponseState st;
  const PumpResponse prior(Pump::ab_mix, {}, stated);
  for (int i = 0; i < 8; ++i) {
    const double a = 200.0 + 100 * i, b = a + 100;
    const double ms = prior.shape(a, b, 5000, 20).pulse_ms / 0.7;  // took 1/0.7 of what was stated
    st.doses[index(Pump::ab_mix)].push_back({a, b, static_cast<int>(std::lround(ms)), 20, kStartWall});
  }
  const PumpResponse m(Pump::ab_mix, st, stated);
  EXPECT_NEAR(m.summary(1000, 20).per_ms / prior.summary(1000, 20).per_ms, 0.7, 0.05);
}

TEST(Response, PhPumpsShareWhatTheyShowAboutTheBuffer) {
  // pH Up showed a buffer four times weaker than typical; pH Down, never
  // used, is planned more carefully than from the prior alone.
  ResponseState st;
  st.doses[index(Pump::ph_up)].push_back(synthetic(Pump::ph_up, 4.5, 6.2, 0.25));
  const auto fresh = plan(PumpResponse(Pump::ph_down, {}, {}), 7.5, 6.0, 5.55, 20);
  const auto informed = plan(PumpResponse(Pump::ph_down, st, {}), 7.5, 6.0, 5.55, 20);
  EXPECT_LT(informed.pulse_ms, fresh.pulse_ms * 0.7);
}

TEST(Response, NeverPlansADoseThatCouldCrossTheBand) {
  // Whatever has been learned, the dose keeps the far edge at the 2 % risk:
  // its 97.5 % prediction stays short of it.
  for (const double hard : {0.25, 1.0, 4.0}) {
    ResponseState st;
    st.doses[index(Pump::ph_up)].push_back(synthetic(Pump::ph_up, 4.2, 5.0, hard));
    for (const double from : {3.0, 4.5, 5.3, 5.45}) {
      const auto d = plan(PumpResponse(Pump::ph_up, st, {}), from, 6.0, 6.45, 20);
      EXPECT_LE(d.high, 6.5) << "from " << from << " hard " << hard;
      EXPECT_GE(d.low, from) << "from " << from << " hard " << hard;
    }
    const auto down = plan(PumpResponse(Pump::ph_down, st, {}), 6.8, 6.0, 5.55, 20);
    EXPECT_GE(down.low, 5.5) << "hard " << hard;
  }
  // TDS: the far edge is the top of the band.
  const auto ab = plan(PumpResponse(Pump::ab_mix, {}, {}), 110, 1225, 1390, 20);
  EXPECT_LE(ab.high, 1400);
  EXPECT_GT(ab.predicted, 110);
}

TEST(Response, ObservationsAreValidated) {
  struct Case { Pump pump; DoseObservation o; const char* words; };
  const Case cases[] = {
      {Pump::ph_up, {5.0, 4.9, 300, 20, 0}, "after must be above before"},
      {Pump::ph_down, {5.0, 5.1, 300, 20, 0}, "after must be below before"},
      {Pump::ph_up, {5.0, 15.0, 300, 20, 0}, "pH must lie within 0..14"},
      {Pump::ab_mix, {300, 6000, 300, 20, 0}, "TDS must lie within 0..5000"},
      {Pump::ph_up, {5.0, 6.0, 0, 20, 0}, "pulse_ms must lie within 1..3000"},
      {Pump::ab_mix, {300, 900, 9000, 20, 0}, "pulse_ms must lie within 1..8000"},
      {Pump::ph_up, {5.0, 6.0, 300, 0, 0}, "volume_l"},
      {Pump::ph_up, {5.0, 6.0, 300, 20, -1}, "wall_ms"},
  };
  for (const auto& c : cases) {
    const auto err = validate_observation(c.pump, c.o);
    ASSERT_TRUE(err) << c.words;
    EXPECT_NE(err->find(c.words), std::string::npos) << *err;
  }
  EXPECT_FALSE(validate_observation(Pump::ph_up, {5.0, 6.0, 300, 20, 0}));
}

PersistentState learned_state() {
  PersistentState s;
  s.response.doses[index(Pump::ph_up)].push_back({4.5, 5.4, 320, 20, kStartWall});
  s.response.doses[index(Pump::ph_down)].push_back({8.0, 6.9, 640, 19.5, kStartWall + 1000});
  s.response.doses[index(Pump::ab_mix)].push_back({300, 600, 1200, 20, kStartWall + 2000});
  s.last_ph_dose_ms = kStartWall + 1000;
  return s;
}

TEST(Response, PersistenceRoundTrips) {
  const auto j = to_json(learned_state());
  EXPECT_EQ(j["version"], 2);
  EXPECT_EQ(j["response"]["ph_down"][0]["pulse_ms"], 640);
  const auto back = persistent_state_from_json(nlohmann::json::parse(j.dump()));
  EXPECT_EQ(to_json(back), j);
  EXPECT_EQ(back.response.doses[index(Pump::ab_mix)].front().after, 600);
  // A version 1 state (before adaptive dosing) loads with nothing learned.
  auto v1 = j;
  v1["version"] = 1;
  v1.erase("response");
  v1.erase("last_ph_dose_ms");
  const auto old = persistent_state_from_json(v1);
  EXPECT_TRUE(old.response.doses[index(Pump::ph_up)].empty());
  EXPECT_FALSE(old.last_ph_dose_ms);
}

TEST(Response, BadPersistedDosesAreNamed) {
  struct Case { const char* pointer; nlohmann::json value; const char* words; };
  const Case cases[] = {
      {"/response/ph_up/0/after", 4.0, "response.ph_up[0]: after must be above before"},
      {"/response/ph_down/0/pulse_ms", 0, "response.ph_down[0]: pulse_ms must lie within"},
      {"/response/ab_mix/0/volume_l", -2, "response.ab_mix[0]: volume_l"},
      {"/response/ph_up/0/before", "x", "response.ph_up[0].before: must be a number"},
      {"/response/ph_up", nlohmann::json::object(), "response.ph_up: must be an array"},
      {"/last_ph_dose_ms", "soon", "last_ph_dose_ms: must be an integer"},
  };
  for (const auto& c : cases) {
    auto j = to_json(learned_state());
    j[nlohmann::json::json_pointer(c.pointer)] = c.value;
    try {
      (void)persistent_state_from_json(j);
      ADD_FAILURE() << c.pointer << " accepted";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(c.words), std::string::npos) << e.what();
    }
  }
  auto j = to_json(learned_state());
  j.erase("response");
  EXPECT_THROW((void)persistent_state_from_json(j), std::runtime_error) << "version 2 needs it";
}

TEST(Response, ResetOnDemandForgetsOnePumpOrAll) {
  ControllerConfig cfg = test_config();
  cfg.control.adaptive = true;
  Rig r(cfg, learned_state());
  r.start();
  auto res = r.c.reset_response(r.now, Pump::ph_up, "bottle swapped");
  ASSERT_TRUE(res.ok) << res.error;
  EXPECT_TRUE(r.c.persistent().response.doses[index(Pump::ph_up)].empty());
  EXPECT_EQ(r.c.persistent().response.doses[index(Pump::ph_down)].size(), 1u);
  r.handle(res.actions);
  EXPECT_NE(r.events.back().detail.find("ph_up reset: bottle swapped"), std::string::npos)
      << r.events.back().detail;
  EXPECT_FALSE(r.c.reset_response(r.now, Pump::water, "x").ok);
  const auto rev = r.c.persistent_revision();
  ASSERT_TRUE(r.c.reset_response(r.now, std::nullopt, "tank refilled").ok);
  EXPECT_GT(r.c.persistent_revision(), rev) << "stored at once";
  for (Pump p : {Pump::ph_up, Pump::ph_down, Pump::ab_mix})
    EXPECT_TRUE(r.c.persistent().response.doses[index(p)].empty());
  EXPECT_EQ(r.c.status(r.now).response[index(Pump::ph_down)].doses, 0);
}

}  // namespace
}  // namespace hydro::core

namespace hydro::core {
namespace {

using namespace hydro::core::testing;

// A reading in the band's outer 0.1 pH is not "there" for adaptive dosing
// (a probe may be off by that much): a trim towards the centre, sized by the
// model alone, in the direction the reservoir came from; never a reversal.
TEST(Response, TrimsAReadingAtTheBandsEdgeButNeverReverses) {
  ControllerConfig cfg = test_config();
  cfg.control.adaptive = true;
  {
    Rig r(cfg);
    r.plant.ph = 5.55;
    r.start();
    ASSERT_TRUE(r.run_until([&] { return !r.pulses_of(Pump::ph_up).empty(); }, 120));
    EXPECT_NE(r.pulses_of(Pump::ph_up).front().reason.find("FIS said 0 ms"), std::string::npos)
        << r.pulses_of(Pump::ph_up).front().reason;
    bool trim = false;
    for (const auto& e : r.events) trim |= e.detail.find("pH Up trim") != std::string::npos;
    EXPECT_TRUE(trim);
    r.run_s(300);
    EXPECT_TRUE(r.pulses_of(Pump::ph_down).empty());
    EXPECT_GT(r.plant.ph, 5.6);
    EXPECT_LT(r.plant.ph, 6.4);
  }
  {
    // Just came up from below: 6.45 gets no pH Down (that would be a reversal).
    PersistentState ps;
    ps.last_ph_direction = PhDirection::up;
    Rig r(cfg, ps);
    r.plant.ph = 6.45;
    r.start();
    r.run_s(300);
    EXPECT_TRUE(r.pulses_of(Pump::ph_down).empty());
    EXPECT_EQ(r.c.persistent().last_ph_direction, PhDirection::up) << "not forgotten in the margin";
  }
  {
    // Off: the paper's band gate exactly.
    ControllerConfig off = test_config();
    off.control.adaptive = false;
    Rig r(off);
    r.plant.ph = 5.55;
    r.start();
    r.run_s(200);
    EXPECT_TRUE(r.pulses.empty());
  }
}

}  // namespace
}  // namespace hydro::core
