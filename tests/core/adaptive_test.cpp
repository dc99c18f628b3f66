// Adaptive dosing in closed loop: the real Controller with the real FIS on the
// calibrated titration reservoir (hydro::reservoir) and variations of it, on
// a virtual clock. Each run counts what a grower would judge: dose cycles to
// the band, pH Up/Down reversals, the worst excursion past the band's far
// edge, and the end state; not only the end state.
#include <cstdlib>
#include <sstream>

#include "real_fis.hpp"
#include "reservoir_plant.hpp"

namespace hydro::core {
namespace {

using namespace hydro::core::testing;

ControllerConfig adaptive_config() {
  ControllerConfig c;  // the shipped defaults: adaptive on, 60 s mixing
  c.control.adaptive = true;
  return c;
}

struct RunResult {
  bool in_band = false;
  int cycles = 0;     // dosing cycles until the bulk was in band
  int reversals = 0;  // pH Up <-> pH Down direction changes
  double overshoot_ph = 0;  // worst bulk excursion past the far edge of the last pH dose
  double ph = 0, tds_ppm = 0;
  std::string doses;  // for the failure message
  std::string pump_alarms;  // no_effect_* and bottle_empty_* raised: none on healthy hardware
};

bool bulk_in_band(const reservoir::Reservoir& r, const Band& b) {
  return r.ph() >= b.ph_min && r.ph() <= b.ph_max && r.tds_ppm() >= b.tds_min_ppm &&
         r.tds_ppm() <= b.tds_max_ppm;
}

RunResult run(const PlantVariation& v, double ph, double tds, const ControllerConfig& cfg,
              double max_s = 7200) {
  BasicRig<ReservoirPlant> rig(cfg, {}, real_fis());
  rig.plant = ReservoirPlant(v, ph, tds);
  rig.start();
  const Band& b = cfg.control.band;
  RunResult res;
  std::optional<Pump> last_ph;
  std::size_t seen = 0;
  const int steps = static_cast<int>(max_s * 10);
  for (int i = 0; i < steps; ++i) {
    rig.step();
    for (; seen < rig.pulses.size(); ++seen) {
      const auto& p = rig.pulses[seen];
      std::ostringstream o;
      o << to_string(p.pump) << " " << p.pulse_ms << " ms at pH " << rig.plant.r.ph() << "; ";
      res.doses += o.str();
      if (p.pump != Pump::ph_up && p.pump != Pump::ph_down) continue;
      if (last_ph && *last_ph != p.pump) ++res.reversals;
      last_ph = p.pump;
    }
    const double now_ph = rig.plant.r.ph();
    if (last_ph == Pump::ph_up) res.overshoot_ph = std::max(res.overshoot_ph, now_ph - b.ph_max);
    if (last_ph == Pump::ph_down) res.overshoot_ph = std::max(res.overshoot_ph, b.ph_min - now_ph);
    if (!res.in_band && bulk_in_band(rig.plant.r, b) && rig.c.state() == CycleState::idle) {
      res.in_band = true;
      res.cycles = static_cast<int>(rig.cycles().size());
    }
    if (res.in_band && !bulk_in_band(rig.plant.r, b)) res.in_band = false;  // must stay there
    if (res.in_band && i % 6000 == 0) break;  // settled in band: stop at the next 10 min mark
  }
  res.ph = rig.plant.r.ph();
  res.tds_ppm = rig.plant.r.tds_ppm();
  for (const auto& a : rig.raised)
    if (a.code.starts_with("no_effect_") || a.code.starts_with("bottle_empty_"))
      res.pump_alarms += a.code + ": " + a.message + "; ";
  return res;
}

std::string describe(const PlantVariation& v, double ph, double tds, const RunResult& r) {
  std::ostringstream o;
  o << "plant buffer x" << v.buffer << " pH Up x" << v.ph_up << " pH Down x" << v.ph_down
    << " AB x" << v.ab << " " << v.volume_l << " L tau " << v.mix_tau_s << " s; start pH " << ph
    << " TDS " << tds << ": end pH " << r.ph << " TDS " << r.tds_ppm << ", " << r.cycles
    << " cycles, " << r.reversals << " reversals, overshoot " << r.overshoot_ph << "; doses: "
    << r.doses;
  return o.str();
}

TEST(AdaptiveClosedLoop, PlantsAndStartsReachTheBandWithoutReversalOrOvershoot) {
  const PlantVariation plants[] = {
      {},                                            // the Table II calibration
      {.buffer = 0.5},                               // soft supply water
      {.buffer = 2.5},                               // hard supply water
      {.ph_up = 2, .ph_down = 2},                    // stronger bottles
      {.ph_up = 0.5, .ph_down = 0.6, .ab = 0.6},     // weaker bottles
      {.volume_l = 12},                              // a small tank
      {.mix_tau_s = 40},                             // slow mixing
      {.buffer = 0.7, .adc_noise_mv = 3, .ph_offset = 0.05},  // a noisy, offset probe
  };
  const double starts[][2] = {{3.5, 1200}, {4.54, 272}, {5.3, 1200}, {7.3, 900}, {9.46, 531},
                              {10.55, 1200}};
  for (const auto& v : plants) {
    for (const auto& s : starts) {
      const auto r = run(v, s[0], s[1], adaptive_config());
      const auto what = describe(v, s[0], s[1], r);
      if (std::getenv("HYDRO_TRACE") != nullptr) std::cout << what << "\n";
      EXPECT_TRUE(r.in_band) << what;
      EXPECT_EQ(r.reversals, 0) << what;
      EXPECT_LE(r.overshoot_ph, 0.0) << what;
      EXPECT_EQ(r.pump_alarms, "") << what;
    }
  }
}

TEST(AdaptiveClosedLoop, TableTwoStartsOnTheCalibratedPlant) {
  // The paper's six experiments (Table II): in band, no reversal, no overshoot,
  // in at most one cycle more than the paper's steps (the first dose of a
  // pump, with nothing learned, is held back from the far edge).
  struct Case { double ph, tds; int paper_steps; };
  const Case cases[] = {{6.35, 110, 1}, {6.09, 946, 1}, {4.02, 272, 2},
                        {4.54, 117, 1}, {10.55, 324, 3}, {9.46, 531, 2}};
  for (const auto& c : cases) {
    const auto r = run({}, c.ph, c.tds, adaptive_config());
    const auto what = describe({}, c.ph, c.tds, r);
    if (std::getenv("HYDRO_TRACE") != nullptr) std::cout << what << "\n";
    EXPECT_TRUE(r.in_band) << what;
    EXPECT_EQ(r.reversals, 0) << what;
    EXPECT_LE(r.overshoot_ph, 0.0) << what;
    EXPECT_LE(r.cycles, c.paper_steps + 1) << what;
  }
}

TEST(AdaptiveClosedLoop, ReversalAfterTheHoldTimeStaysInTheBand) {
  // Left 0.2 below the band by a pH Down dose: the paper's rule holds pH Up
  // back for ever (within the 0.3 margin); adaptive allows it after
  // reversal_hold_s, with a dose the model keeps inside the band.
  PersistentState ps;
  ps.last_ph_direction = PhDirection::down;
  ps.last_ph_dose_ms = kStartWall;
  auto cfg = adaptive_config();
  cfg.control.reversal_hold_s = 1800;
  BasicRig<ReservoirPlant> rig(cfg, ps, real_fis());
  rig.plant = ReservoirPlant({.buffer = 0.5, .adc_noise_mv = 3}, 5.3, 1200);  // noise: a still probe reads stuck
  rig.start();
  rig.run_s(1700);
  EXPECT_TRUE(rig.pulses.empty()) << "held back inside the hold time";
  EXPECT_NE(rig.c.status(rig.now).cycle_detail.find("held back"), std::string::npos);
  ASSERT_TRUE(rig.run_until([&] { return !rig.pulses.empty(); }, 300));
  EXPECT_EQ(rig.pulses.front().pump, Pump::ph_up);
  EXPECT_NE(rig.pulses.front().reason.find("FIS said"), std::string::npos) << rig.pulses.front().reason;
  double worst = 0;
  for (int i = 0; i < 6000; ++i) {
    rig.step();
    worst = std::max(worst, rig.plant.r.ph() - 6.5);
  }
  EXPECT_LE(worst, 0.0);
  EXPECT_GE(rig.plant.r.ph(), 5.5);
  // The paper's policy: still held back.
  auto paper = cfg;
  paper.control.adaptive = false;
  BasicRig<ReservoirPlant> held(paper, ps, paper_fis());
  held.plant = ReservoirPlant({.buffer = 0.5, .adc_noise_mv = 3}, 5.3, 1200);  // noise: a still probe reads stuck
  held.start();
  held.run_s(3600);
  EXPECT_TRUE(held.pulses.empty());
}

TEST(AdaptiveClosedLoop, StatedBottlesReachTheBandInFewerCycles) {
  // The grower states the bottles (dosing.pumps.<pump>.bottle), each 10 %
  // off: Table II experiment 1 (110 ppm) takes one AB dose instead of two,
  // and no start reverses or overshoots.
  auto cfg = adaptive_config();
  cfg.dosing.bottles[index(Pump::ph_up)] = KnownBottle{1.053 * 1.1, 0, 1.2};
  cfg.dosing.bottles[index(Pump::ph_down)] = KnownBottle{0.995 / 1.1, 0, 1.2};
  cfg.dosing.bottles[index(Pump::ab_mix)] = KnownBottle{0, 86'800 / 1.1, 1.2};
  const auto unknown = run({}, 6.35, 110, adaptive_config());
  const auto stated = run({}, 6.35, 110, cfg);
  EXPECT_EQ(unknown.cycles, 2) << describe({}, 6.35, 110, unknown);
  EXPECT_EQ(stated.cycles, 1) << describe({}, 6.35, 110, stated);
  const double starts[][2] = {{6.35, 110}, {3.0, 1200}, {4.54, 117}, {10.55, 324}, {11.0, 1200}};
  for (const PlantVariation v : {PlantVariation{}, PlantVariation{.buffer = 0.25}, PlantVariation{.buffer = 4}}) {
    for (const auto& s : starts) {
      const auto r = run(v, s[0], s[1], cfg);
      const auto what = describe(v, s[0], s[1], r);
      EXPECT_TRUE(r.in_band) << what;
      EXPECT_EQ(r.reversals, 0) << what;
      EXPECT_LE(r.overshoot_ph, 0.0) << what;
      EXPECT_EQ(r.pump_alarms, "") << what;
    }
  }
}

// The reservoir plant with bottles that can run dry: a dry pump runs and
// moves nothing.
struct DryablePlant : ReservoirPlant {
  using ReservoirPlant::ReservoirPlant;
  void run(Pump p, int ms) {
    if (dry[index(p)])
      mix(ms / 1000.0);
    else
      ReservoirPlant::run(p, ms);
  }
  std::array<bool, kPumpCount> dry{};
};

TEST(AdaptiveClosedLoop, DryBottleIsCaughtWithinTwoDoses) {
  // In band after the first doses taught the response; then the reservoir
  // drifts out (acid or base from the crop) and the bottle that would bring
  // it back is dry: bottle_empty_<pump> locks it out after at most 2 of its
  // doses, before no_effect's 3.
  struct Case {
    PlantVariation plant;
    double start_ph;
    Pump pump;
    Pump drift;  // run directly on the plant: what pushes it out of band
    int drift_ms;
  };
  const Case cases[] = {
      {{}, 4.5, Pump::ph_up, Pump::ph_down, 1500},
      {{.buffer = 0.5}, 4.5, Pump::ph_up, Pump::ph_down, 800},
      {{.buffer = 2.5}, 4.5, Pump::ph_up, Pump::ph_down, 4000},
      {{.ph_up = 0.5, .ph_down = 0.6}, 4.5, Pump::ph_up, Pump::ph_down, 2000},
      {{}, 8.5, Pump::ph_down, Pump::ph_up, 1500},
      {{.buffer = 2.5}, 8.5, Pump::ph_down, Pump::ph_up, 4000},
  };
  for (const auto& k : cases) {
    BasicRig<DryablePlant> rig(adaptive_config(), {}, real_fis());
    auto plant = k.plant;
    plant.adc_noise_mv = 3;  // a still probe that reads exactly the same is stuck
    rig.plant = DryablePlant(plant, k.start_ph, 1200);
    rig.start();
    const Band& b = adaptive_config().control.band;
    auto in_band = [&] {
      return rig.plant.r.ph() > b.ph_min && rig.plant.r.ph() < b.ph_max &&
             rig.c.state() == CycleState::idle;
    };
    ASSERT_TRUE(rig.run_until(in_band, 3600)) << to_string(k.pump) << " buffer x" << k.plant.buffer;
    rig.plant.ReservoirPlant::run(k.drift, k.drift_ms);
    rig.plant.dry[index(k.pump)] = true;
    const auto before = rig.pulses_of(k.pump).size();
    const std::string code = std::string("bottle_empty_") + to_string(k.pump);
    ASSERT_TRUE(rig.run_until([&] { return rig.open_alarm(code).has_value(); }, 3600))
        << to_string(k.pump) << " buffer x" << k.plant.buffer << ": pH " << rig.plant.r.ph();
    EXPECT_LE(rig.pulses_of(k.pump).size() - before, 2u) << to_string(k.pump) << " buffer x" << k.plant.buffer;
    EXPECT_FALSE(rig.alarm_raised(std::string("no_effect_") + to_string(k.pump)));
    EXPECT_TRUE(rig.c.status(rig.now).pumps[index(k.pump)].locked_out);
    // The grower refills it (a size was never stated: refill needs one) and
    // sets its size: the lockout goes, dosing resumes.
    EXPECT_FALSE(rig.c.set_bottle(rig.now, k.pump, std::nullopt).ok);
    rig.plant.dry[index(k.pump)] = false;
    auto set = rig.c.set_bottle(rig.now, k.pump, 1000.0);
    ASSERT_TRUE(set.ok) << set.error;
    rig.handle(set.actions);
    EXPECT_FALSE(rig.open_alarm(code));
    EXPECT_FALSE(rig.c.status(rig.now).pumps[index(k.pump)].locked_out);
    const auto locked = rig.pulses_of(k.pump).size();
    EXPECT_TRUE(rig.run_until([&] { return rig.pulses_of(k.pump).size() > locked; }, 600));
  }
}

TEST(AdaptiveClosedLoop, OffSwitchIsThePapersDose) {
  // control.adaptive false with the paper's FIS (config/paper.json): its
  // answer is sent as is (689 ms at pH 4.54, the paper's simulation); on:
  // shaped, and the reason says why.
  for (const bool adaptive : {false, true}) {
    auto cfg = adaptive_config();
    cfg.control.adaptive = adaptive;
    BasicRig<ReservoirPlant> rig(cfg, {}, paper_fis());
    rig.plant = ReservoirPlant({}, 4.54, 1200);
    rig.start();
    ASSERT_TRUE(rig.run_until([&] { return !rig.pulses.empty(); }, 60));
    const auto& p = rig.pulses.front();
    const bool shaped = p.reason.find("FIS said") != std::string::npos;
    EXPECT_EQ(shaped, adaptive) << p.reason;
    if (!adaptive) {
      EXPECT_NEAR(p.pulse_ms, 689, 40) << p.reason;
    } else {
      EXPECT_LT(p.pulse_ms, 689) << p.reason;
      const auto s = rig.c.status(rig.now);
      ASSERT_TRUE(s.last_shaping);
      EXPECT_EQ(s.last_shaping->sent_ms, p.pulse_ms);
      EXPECT_NEAR(s.last_shaping->fis_ms, 689, 40);
      EXPECT_LE(s.last_shaping->high, 6.5);
    }
  }
}

}  // namespace
}  // namespace hydro::core
