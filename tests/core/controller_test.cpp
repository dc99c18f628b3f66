// Scenario tests of the full control cycle on a virtual clock (see rig.hpp).
#include <nlohmann/json.hpp>

#include "rig.hpp"

namespace hydro::core {
namespace {

using namespace hydro::core::testing;

TEST(Cycle, AcidLowTdsStartReachesTheBand) {
  Rig r;
  r.plant.ph = 4.5;
  r.plant.tds_ppm = 300;
  r.plant.ph_per_up_ms = 0.001;  // a weak pH Up: the AB mix pulls pH back under the band
  r.start();
  ASSERT_TRUE(r.run_until([&] { return in_band(r.plant) && r.c.state() == CycleState::idle; }, 1800))
      << "pH " << r.plant.ph << " TDS " << r.plant.tds_ppm;
  EXPECT_FALSE(r.pulses_of(Pump::ph_up).empty());
  EXPECT_FALSE(r.pulses_of(Pump::ab_mix).empty());
  EXPECT_TRUE(r.pulses_of(Pump::ph_down).empty());
  EXPECT_GE(r.cycles().size(), 2u) << "pH needs more than one step, as in the paper";
  expect_no_up_and_down_in_one_cycle(r);
  // pH dose first, then AB mix, each after the previous one's DONE.
  EXPECT_EQ(r.pulses.front().pump, Pump::ph_up);
  EXPECT_NE(r.pulses.front().reason.find("fis: ph=4."), std::string::npos) << r.pulses.front().reason;
  // Stays quiet in band.
  const auto n = r.pulses.size();
  r.run_s(600);
  EXPECT_EQ(r.pulses.size(), n);
  EXPECT_TRUE(r.raised.empty()) << r.raised.front().code << ": " << r.raised.front().message;
}

TEST(Cycle, MixesBeforeMeasuringAgain) {
  Rig r;
  r.plant.ph = 4.8;
  r.start();
  ASSERT_TRUE(r.run_until([&] { return r.pulses.size() == 1; }, 60));
  ASSERT_TRUE(r.run_until([&] { return r.c.state() == CycleState::mixing; }, 10));
  const auto t0 = r.now.mono_ms;
  const auto s = r.c.status(r.now);
  ASSERT_TRUE(s.next_step_in_s);
  EXPECT_NEAR(*s.next_step_in_s, 60.0, 0.2);
  ASSERT_TRUE(r.run_until([&] { return r.c.state() == CycleState::measuring; }, 120));
  EXPECT_NEAR(static_cast<double>(r.now.mono_ms - t0) / 1000.0, 60.0, 0.2);
}

TEST(Cycle, NeverUpAndDownInOneCycleEvenIfTheFisAsks) {
  Rig r(test_config(), {}, [](double, double) {
    return FisOutput{800, 800, 0, true, true, false};
  });
  r.plant.ph = 7.2;
  r.start();
  r.run_s(600);
  EXPECT_TRUE(r.pulses_of(Pump::ph_up).empty());
  EXPECT_FALSE(r.pulses_of(Pump::ph_down).empty());
  expect_no_up_and_down_in_one_cycle(r);
}

TEST(Cycle, FisOutputAboveTheCapIsClamped) {
  Rig r(test_config(), {}, [](double, double) { return FisOutput{9000, 0, 0, true, false, false}; });
  r.plant.ph = 4.0;
  r.start();
  ASSERT_TRUE(r.run_until([&] { return !r.pulses.empty(); }, 60));
  EXPECT_EQ(r.pulses.front().pulse_ms, 2000);
  EXPECT_NE(r.pulses.front().reason.find("clamped to the per-dose cap"), std::string::npos);
  EXPECT_DOUBLE_EQ(r.pulses.front().volume_ml, 111.2);  // 2 s at 55.6 mL/s
}

TEST(Cycle, UnfiredOrTinyOutputsAreSkipped) {
  struct Case { FisOutput out; const char* detail; };
  const Case cases[] = {
      {{30, 0, 0, true, false, false}, "below the minimum pulse 50 ms"},
      {{900, 0, 0, false, false, false}, "nothing to dose"},
      {{std::nan(""), 0, 0, true, false, false}, "nothing to dose"},
  };
  for (const auto& c : cases) {
    Rig r(test_config(), {}, [&](double, double) { return c.out; });
    r.plant.ph = 5.3;
    r.start();
    r.run_s(120);
    EXPECT_TRUE(r.pulses.empty());
    EXPECT_EQ(r.c.state(), CycleState::idle);
    EXPECT_NE(r.c.status(r.now).cycle_detail.find(c.detail), std::string::npos)
        << r.c.status(r.now).cycle_detail;
  }
}

TEST(Caps, DailyCapHoldsAcrossARestart) {
  PersistentState saved;
  {
    Rig r(small_day_cap());
    r.plant.ph = 4.0;
    r.plant.empty[index(Pump::ph_up)] = true;  // pH never rises: the FIS keeps asking
    r.start();
    r.run_s(900);
    EXPECT_EQ(r.total_ms(Pump::ph_up), 3000);
    EXPECT_EQ(r.c.status(r.now).pumps[index(Pump::ph_up)].today.ms, 3000);
    saved = persistent_state_from_json(nlohmann::json::parse(to_json(r.c.persistent()).dump()));
  }
  Rig r(small_day_cap(), saved);
  r.now = {5000, kStartWall + 1000 * 1000, 0};  // same day, new process
  r.plant.ph = 4.0;
  r.start();
  r.run_s(900);
  EXPECT_TRUE(r.pulses_of(Pump::ph_up).empty()) << "restart doubled the day's dose";
  EXPECT_TRUE(std::any_of(r.events.begin(), r.events.end(), [](const CycleEvent& e) {
    return e.detail.find("ph_up at its daily cap") != std::string::npos;
  }));
  auto m = r.c.manual_dose(r.now, Pump::ph_up, 100);
  EXPECT_FALSE(m.ok);
  EXPECT_NE(m.error.find("today's cap"), std::string::npos) << m.error;
  // The next local day opens a fresh budget.
  r.now.wall_ms += kDayMs;
  ASSERT_TRUE(r.run_until([&] { return !r.pulses_of(Pump::ph_up).empty(); }, 300));
}

TEST(Caps, DayFollowsTheLocalOffset) {
  EXPECT_EQ(local_day({0, kStartWall, 0}), 19844);
  EXPECT_EQ(local_day({0, kStartWall, -7 * 3600}), 19843);  // 23:00 the evening before
  EXPECT_EQ(local_day({0, -1, 0}), -1);
}

// Issue 20, item 7: a restart under another TZ moved the local day forward
// and reopened the cap. The day now ends at the later of its midnights under
// the offset it began with and the present one.
TEST(Caps, ARestartUnderAnotherTimeZoneNeverReopensTheDay) {
  PersistentState saved;
  {
    Rig r(small_day_cap());
    r.now.utc_offset_s = -7 * 3600;  // 23:00 local, 2024-04-30
    r.plant.ph = 4.0;
    r.plant.empty[index(Pump::ph_up)] = true;
    r.start();
    r.run_s(900);
    ASSERT_EQ(r.total_ms(Pump::ph_up), 3000);
    saved = persistent_state_from_json(nlohmann::json::parse(to_json(r.c.persistent()).dump()));
  }
  Rig r(small_day_cap(), saved);
  r.now = {5000, kStartWall + 900 * 1000, 14 * 3600};  // 20:15 local, 2024-05-01
  r.plant.ph = 4.0;
  r.plant.empty[index(Pump::ph_up)] = true;
  r.start();
  r.run_s(1200);
  EXPECT_TRUE(r.pulses_of(Pump::ph_up).empty()) << "the new zone's date reopened the cap";
  EXPECT_FALSE(r.c.manual_dose(r.now, Pump::ph_up, 100).ok);
  // Midnight of the zone the day began in (07:00Z) ends it.
  ASSERT_TRUE(r.run_until([&] { return !r.pulses_of(Pump::ph_up).empty(); }, 3600));
  EXPECT_GE(r.now.wall_ms, kStartWall + 3600 * 1000);
}

TEST(Caps, PendingDoseFromACrashIsCountedOnce) {
  PersistentState ps;
  ps.day = local_day({0, kStartWall, 0});
  ps.last_dose_id = 4;
  ps.today[index(Pump::ph_up)] = {1000, 55};
  Rig r(small_day_cap(), ps);
  r.plant.ph = 6.0;
  r.start({{4, Pump::ph_up, 1000, 55, kStartWall - 5000},   // already in the totals
           {5, Pump::ph_up, 1500, 82.5, kStartWall - 2000},  // sent, never persisted
           {3, Pump::ph_up, 500, 27.5, kStartWall - kDayMs}});
  EXPECT_EQ(r.c.persistent().today[index(Pump::ph_up)].ms, 2500);
  EXPECT_EQ(r.c.persistent().last_dose_id, 5);
  auto m = r.c.manual_dose(r.now, Pump::ph_up, 500);
  ASSERT_TRUE(m.ok) << m.error;
  r.handle(m.actions);
  EXPECT_EQ(r.pulses.back().dose_id, 6);
  EXPECT_EQ(r.c.persistent().today[index(Pump::ph_up)].ms, 3000);
}

// The app's pending list need not be sorted: every dose above the persisted
// last_dose_id counts, whatever order they come in.
TEST(Caps, PendingDosesCountInAnyOrder) {
  PersistentState ps;
  ps.day = local_day({0, kStartWall, 0});
  ps.last_dose_id = 4;
  Rig r(small_day_cap(), ps);
  r.plant.ph = 6.0;
  r.start({{6, Pump::ph_up, 1000, 55, kStartWall - 1000},
           {5, Pump::ph_up, 1500, 82.5, kStartWall - 2000}});
  EXPECT_EQ(r.c.persistent().today[index(Pump::ph_up)].ms, 2500);
  EXPECT_EQ(r.c.persistent().last_dose_id, 6);
}

TEST(Lockout, NoEffectLocksThePumpUntilAcknowledged) {
  Rig r;
  r.plant.ph = 4.5;
  r.plant.empty[index(Pump::ph_up)] = true;
  r.start();
  ASSERT_TRUE(r.run_until([&] { return r.alarm_raised("no_effect_ph_up"); }, 1800));
  EXPECT_EQ(r.pulses_of(Pump::ph_up).size(), 3u);
  r.run_s(600);
  EXPECT_EQ(r.pulses_of(Pump::ph_up).size(), 3u) << "dosed a locked-out pump";
  EXPECT_EQ(r.c.state(), CycleState::lockout);
  const auto s = r.c.status(r.now);
  EXPECT_TRUE(s.pumps[index(Pump::ph_up)].locked_out);
  EXPECT_TRUE(s.alarm_active);
  EXPECT_FALSE(r.c.manual_dose(r.now, Pump::ph_up, 200).ok);
  // The grower refills the bottle and acknowledges.
  r.plant.empty[index(Pump::ph_up)] = false;
  auto ack = r.c.ack_alarm(r.now, *r.open_alarm("no_effect_ph_up"));
  ASSERT_TRUE(ack.ok);
  r.handle(ack.actions);
  EXPECT_FALSE(r.open_alarm("no_effect_ph_up"));
  ASSERT_TRUE(r.run_until([&] { return r.pulses_of(Pump::ph_up).size() > 3; }, 300));
  EXPECT_FALSE(r.c.ack_alarm(r.now, 999).ok);
}

TEST(Lockout, EmptyAbBottle) {
  Rig r;
  r.plant.tds_ppm = 400;
  r.plant.empty[index(Pump::ab_mix)] = true;
  r.start();
  ASSERT_TRUE(r.run_until([&] { return r.alarm_raised("no_effect_ab_mix"); }, 1800));
  EXPECT_EQ(r.pulses_of(Pump::ab_mix).size(), 3u);
}

TEST(Level, FillsToTargetThenMixesBeforeDosing) {
  Rig r;
  r.plant.volume_l = 17.5;
  r.plant.ph = 5.0;
  r.start();
  ASSERT_TRUE(r.run_until([&] { return !r.pulses.empty(); }, 60));
  EXPECT_EQ(r.pulses.front().pump, Pump::water);
  EXPECT_EQ(r.c.state(), CycleState::filling);
  ASSERT_TRUE(r.run_until([&] { return r.c.state() == CycleState::mixing; }, 300));
  const auto fill_end = r.now.mono_ms;
  EXPECT_GE(r.plant.volume_l, 19.9);  // the sonar resolves ~0.02 L
  EXPECT_LE(r.plant.volume_l, 21.0);
  for (const auto& p : r.pulses) EXPECT_EQ(p.pump, Pump::water) << "dosed while filling";
  ASSERT_TRUE(r.run_until([&] { return !r.pulses_of(Pump::ph_up).empty(); }, 300));
  EXPECT_GE(r.now.mono_ms - fill_end, 60000) << "dosed before the mixing wait after the fill";
  EXPECT_TRUE(std::any_of(r.events.begin(), r.events.end(), [](const CycleEvent& e) {
    return e.from == CycleState::filling && e.detail.find("fill finished") != std::string::npos;
  }));
}

TEST(Level, ChunkStopsEarlyAtTheTarget) {
  Rig r;
  r.plant.volume_l = 17.0;
  r.plant.water_l_per_ms = 0.0003;  // the supply runs 3x faster than calibrated
  r.start();
  ASSERT_TRUE(r.run_until([&] { return r.stops > 0; }, 60));
  EXPECT_LT(r.plant.volume_l, 21.5);
}

TEST(Level, EmptySupplyLocksOutTheWaterPump) {
  Rig r;
  r.plant.volume_l = 17.0;
  r.plant.empty[index(Pump::water)] = true;
  r.start();
  ASSERT_TRUE(r.run_until([&] { return r.alarm_raised("fill_no_rise"); }, 600));
  EXPECT_LE(r.total_ms(Pump::water), 60000 + 30000);  // no_rise_s plus the chunk running then
  const auto n = r.pulses_of(Pump::water).size();
  r.run_s(600);
  EXPECT_EQ(r.pulses_of(Pump::water).size(), n);
  EXPECT_TRUE(r.c.status(r.now).pumps[index(Pump::water)].locked_out);
}

TEST(Level, SlowSupplyHitsTheFillTimeout) {
  // A bucket with room for more than max_fill_s of pumping: with the
  // default 25 L bucket the capacity rule below stops the fill first.
  auto cfg = test_config();
  cfg.level.reservoir.capacity_l = 60;
  Rig r(cfg);
  r.plant.volume_l = 10.0;
  r.plant.water_l_per_ms = 0.00002;  // 20 mL/s: 300 s give only 6 L
  r.start();
  ASSERT_TRUE(r.run_until([&] { return r.alarm_raised("fill_timeout"); }, 900));
  EXPECT_LE(r.total_ms(Pump::water), 300000);
  EXPECT_FALSE(r.alarm_raised("fill_no_rise"));
  // Dosing goes on after the water lockout (after the mixing wait).
  r.plant.ph = 4.8;
  ASSERT_TRUE(r.run_until([&] { return !r.pulses_of(Pump::ph_up).empty(); }, 300));
}

TEST(Level, NoisySonarWhileFillingAlarmsAndEndsTheFill) {
  Rig r;
  r.plant.volume_l = 12.0;  // several chunks to the target
  r.start();
  ASSERT_TRUE(r.run_until([&] { return !r.pulses.empty(); }, 60));
  ASSERT_EQ(r.c.state(), CycleState::filling);
  r.plant.sonar_noise_us = 58;  // +-1 cm: +-0.7 L, over the settle spread, under the spike limit
  ASSERT_TRUE(r.run_until([&] { return r.alarm_raised("readings_unsettled"); }, 400));
  EXPECT_NE(r.c.state(), CycleState::filling);
  EXPECT_EQ(r.pulses_of(Pump::water).size(), 1u) << "no chunk is pumped blind";
  auto manual = r.c.manual_dose(r.now, Pump::ph_down, 300);
  EXPECT_TRUE(manual.ok) << manual.error;
  r.handle(manual.actions);
  // No decision on readings that do not settle: nothing automatic, the alarm stays.
  r.plant.ph = 4.8;
  r.run_s(600);
  EXPECT_TRUE(r.pulses_of(Pump::ph_up).empty());
  EXPECT_EQ(r.pulses_of(Pump::water).size(), 1u);
  EXPECT_TRUE(r.open_alarm("readings_unsettled"));
  r.plant.sonar_noise_us = 0;
  ASSERT_TRUE(r.run_until([&] { return !r.pulses_of(Pump::ph_up).empty(); }, 900));
  EXPECT_FALSE(r.open_alarm("readings_unsettled"));
  EXPECT_GE(r.plant.volume_l, 19.9) << "the fill is taken up again once the level settles";
}

TEST(Level, HourlyLimit) {
  auto cfg = test_config();
  cfg.level.max_fill_s = 100;
  cfg.level.max_fill_per_hour_s = 150;
  Rig r(cfg);
  r.plant.volume_l = 10.0;
  r.plant.water_l_per_ms = 0.00004;  // 40 mL/s: 100 s give 4 L
  r.start();
  ASSERT_TRUE(r.run_until([&] { return r.alarm_raised("fill_timeout"); }, 900));
  auto ack = r.c.ack_alarm(r.now, *r.open_alarm("fill_timeout"));
  r.handle(ack.actions);
  ASSERT_TRUE(r.run_until([&] { return r.alarm_raised("fill_hourly_limit"); }, 900));
  EXPECT_LE(r.total_ms(Pump::water), 150000);
}

TEST(Link, DownMidCycleSendsNothingAndResumes) {
  Rig r;
  r.plant.ph = 4.5;
  r.plant.tds_ppm = 300;
  r.start();
  // ph_up runs; AB mix is queued behind it.
  ASSERT_TRUE(r.run_until([&] { return r.running.has_value(); }, 60));
  ASSERT_EQ(r.pulses.size(), 1u);
  r.set_link(false);
  EXPECT_EQ(r.c.state(), CycleState::link_down);
  r.run_s(300);  // the rig fails on any pulse while the link is down
  EXPECT_EQ(r.pulses.size(), 1u);
  EXPECT_TRUE(r.alarm_raised("link_down"));
  EXPECT_FALSE(r.c.manual_dose(r.now, Pump::ph_up, 100).ok);
  r.set_link(true);
  EXPECT_EQ(r.c.state(), CycleState::measuring);
  ASSERT_TRUE(r.run_until([&] { return r.pulses.size() > 1; }, 120));
  EXPECT_TRUE(std::any_of(r.cleared.begin(), r.cleared.end(),
                          [](const auto& a) { return a.code == "link_down"; }));
}

TEST(Link, ShortDropRaisesNoAlarm) {
  Rig r;
  r.start();
  r.run_s(30);
  r.set_link(false);
  r.run_s(5);
  r.set_link(true);
  r.run_s(30);
  EXPECT_FALSE(r.alarm_raised("link_down"));
}

TEST(Sensors, FaultyPhProbeStopsPhDosingOnly) {
  Rig r;
  r.plant.ph = 4.5;
  r.plant.tds_ppm = 300;
  r.plant.ph_probe_na = true;
  r.start();
  ASSERT_TRUE(r.run_until([&] { return !r.pulses.empty(); }, 120));
  EXPECT_TRUE(r.alarm_raised("sensor_ph"));
  r.run_s(300);
  EXPECT_TRUE(r.pulses_of(Pump::ph_up).empty());
  EXPECT_FALSE(r.pulses_of(Pump::ab_mix).empty()) << "TDS is healthy: AB mix goes on";
  const auto s = nlohmann::json(to_json(r.c.status(r.now)));
  EXPECT_TRUE(s["ph"].is_null());
  EXPECT_EQ(s["sensors"]["ph"]["fault"], "na");
  r.plant.ph_probe_na = false;
  ASSERT_TRUE(r.run_until([&] { return !r.pulses_of(Pump::ph_up).empty(); }, 300));
  EXPECT_TRUE(std::any_of(r.cleared.begin(), r.cleared.end(),
                          [](const auto& a) { return a.code == "sensor_ph"; }));
}

TEST(Sensors, BothProbesFaultyMeansNoDecision) {
  Rig r;
  r.plant.ph = 4.5;
  r.start();
  r.run_s(20);
  r.plant.ph_probe_na = true;
  r.plant.tds_probe_na = true;
  r.run_s(300);
  EXPECT_EQ(r.c.state(), CycleState::sensor_fault);
  EXPECT_TRUE(r.alarm_raised("sensor_ph"));
  EXPECT_TRUE(r.alarm_raised("sensor_tds"));
}

TEST(Sensors, NoSamplesAtAllGoStale) {
  Rig r;
  r.sampling = false;
  r.start();
  r.run_s(15);
  EXPECT_TRUE(r.alarm_raised("sensor_ph"));
  EXPECT_TRUE(r.alarm_raised("sensor_volume"));
  EXPECT_EQ(r.c.status(r.now).sensors[index(Sensor::ph)].fault, SensorFault::stale);
  EXPECT_TRUE(r.pulses.empty());
}

TEST(Commands, PauseStopsAndResumeContinues) {
  Rig r;
  r.plant.ph = 4.5;
  r.plant.tds_ppm = 300;
  r.start();
  ASSERT_TRUE(r.run_until([&] { return r.running.has_value(); }, 60));
  auto p = r.c.pause(r.now);
  ASSERT_TRUE(p.ok);
  r.handle(p.actions);
  EXPECT_EQ(r.stops, 1);
  EXPECT_EQ(r.c.state(), CycleState::paused);
  const auto n = r.pulses.size();
  r.run_s(600);
  EXPECT_EQ(r.pulses.size(), n);
  EXPECT_TRUE(r.c.status(r.now).paused);
  // A manual dose is still possible (and capped) while paused.
  auto m = r.c.manual_dose_ml(r.now, Pump::ab_mix, 55.6);
  ASSERT_TRUE(m.ok) << m.error;
  r.handle(m.actions);
  EXPECT_EQ(r.pulses.back().pulse_ms, 1000);
  EXPECT_EQ(r.pulses.back().reason, "manual");
  r.run_s(5);
  auto res = r.c.resume(r.now);
  r.handle(res.actions);
  ASSERT_TRUE(r.run_until([&] { return r.pulses.size() > n + 1; }, 120));
}

TEST(Commands, LostDoneDoesNotBlockForever) {
  Rig r;
  r.start();
  r.handle(r.c.pause(r.now).actions);
  auto m = r.c.manual_dose(r.now, Pump::ph_down, 500);
  ASSERT_TRUE(m.ok) << m.error;
  r.handle(m.actions);
  r.running.reset();  // the DONE event is lost on the wire
  r.run_s(3.4);
  EXPECT_FALSE(r.c.manual_dose(r.now, Pump::ph_down, 500).ok) << "still inside pulse + grace";
  r.run_s(0.2);
  EXPECT_TRUE(r.c.manual_dose(r.now, Pump::ph_down, 500).ok);
}

TEST(Commands, OnlyTheDoneOfThePulseInFlightEndsIt) {
  struct Case { const char* name; bool accepted; int done_ms; bool ends; };
  const Case cases[] = {
      {"its own DONE", true, 1500, true},
      {"its own DONE within the MCU's tick", true, 1510, true},
      {"a late DONE of an earlier 500 ms pulse", true, 500, false},
      {"a DONE before the OK", false, 1500, false},
  };
  for (const auto& c : cases) {
    Rig r;
    r.start();
    r.handle(r.c.pause(r.now).actions);
    auto m = r.c.manual_dose(r.now, Pump::ph_down, 1500);
    ASSERT_TRUE(m.ok) << m.error;
    if (c.accepted) {
      r.handle(m.actions);
      r.running.reset();  // the test delivers the DONE itself
    }
    r.handle(r.c.on_pulse_done(r.now, Pump::ph_down, c.done_ms));
    if (c.accepted) {
      EXPECT_EQ(r.c.status(r.now).pumps[index(Pump::ph_down)].on, !c.ends) << c.name;
    }
    EXPECT_EQ(r.c.manual_dose(r.now, Pump::ph_up, 300).ok, c.ends) << c.name;
    // Whatever came, the grace period ends the pulse.
    r.run_s(1.5 + 3.1);
    EXPECT_TRUE(r.c.manual_dose(r.now, Pump::ph_up, 300).ok) << c.name;
  }
}

TEST(Commands, PauseSurvivesARestart) {
  Rig a;
  a.start();
  a.handle(a.c.pause(a.now).actions);
  Rig b(test_config(), a.c.persistent());
  b.plant.ph = 4.5;
  b.start();
  b.run_s(200);
  EXPECT_EQ(b.c.state(), CycleState::paused);
  EXPECT_TRUE(b.pulses.empty());
}

TEST(Commands, ManualDoseIsValidated) {
  Rig r;
  r.start();
  r.run_s(10);
  struct Case { Pump pump; int ms; const char* error; };
  const Case cases[] = {
      {Pump::ph_up, 2500, "per-dose cap of 2000 ms"},
      {Pump::ph_down, 20, "below the minimum pulse"},
      {Pump::water, 31000, "per-dose cap of 30000 ms"},
  };
  for (const auto& c : cases) {
    const auto res = r.c.manual_dose(r.now, c.pump, c.ms);
    EXPECT_FALSE(res.ok);
    EXPECT_NE(res.error.find(c.error), std::string::npos) << res.error;
    EXPECT_TRUE(res.actions.empty());
  }
  EXPECT_FALSE(r.c.manual_dose_ml(r.now, Pump::ph_up, -1).ok);
  auto ok = r.c.manual_dose(r.now, Pump::ph_down, 300);
  ASSERT_TRUE(ok.ok) << ok.error;
  r.handle(ok.actions);
  auto busy = r.c.manual_dose(r.now, Pump::ab_mix, 300);
  EXPECT_FALSE(busy.ok);
  EXPECT_NE(busy.error.find("busy"), std::string::npos);
  EXPECT_EQ(r.c.status(r.now).pumps[index(Pump::ph_down)].today.ms, 300);
  EXPECT_TRUE(r.c.status(r.now).pumps[index(Pump::ph_down)].on);
}

TEST(Commands, RejectedPulseIsRefundedAndAlarmed) {
  Rig r;
  r.start();
  r.run_s(10);
  auto ok = r.c.manual_dose(r.now, Pump::ph_down, 300);
  ASSERT_TRUE(ok.ok);
  const auto id = std::get<SendPulse>(ok.actions.front()).dose_id;
  r.handle(r.c.on_pulse_rejected(r.now, id, "busy"));
  EXPECT_EQ(r.c.persistent().today[index(Pump::ph_down)].ms, 0);
  EXPECT_TRUE(r.alarm_raised("pulse_rejected"));
}

TEST(Commands, SetBandIsValidatedAndPersisted) {
  Rig r;
  r.start();
  EXPECT_FALSE(r.c.set_band(r.now, {6.4, 6.3, {}, {}, {}, {}}).ok);
  auto res = r.c.set_band(r.now, {5.8, 6.2, {}, {}, {}, {}});
  ASSERT_TRUE(res.ok) << res.error;
  const auto s = r.c.status(r.now);
  EXPECT_DOUBLE_EQ(s.band.ph_min, 5.8);
  EXPECT_DOUBLE_EQ(s.band.tds_min_ppm, 1050);
  EXPECT_EQ(s.band_source, "operator");
  ASSERT_TRUE(r.c.persistent().band);
  EXPECT_DOUBLE_EQ(r.c.persistent().band->ph_max, 6.2);
}

// Issue 20, item 10: 13.8..14 was refused as narrower than 0.2 (floating
// point subtraction), and 0..0.2, which the pH sensor (1..13) never reads,
// was accepted.
TEST(Commands, SetBandJudgesWidthsInDecimalsAndKeepsToTheSensorRange) {
  struct Case {
    Controller::BandChange change;
    const char* error;  // nullptr: accepted
  };
  auto cfg = test_config();
  cfg.sensors.ph_limits.max = 14;
  const Case cases[] = {
      {{13.8, 14.0, {}, {}, {}, {}}, nullptr},
      {{6.1, 6.3, {}, {}, {}, {}}, nullptr},
      {{6.15, 6.3, {}, {}, {}, {}}, "at least 0.2 above"},
      {{0.0, 0.2, {}, {}, {}, {}}, "outside what the pH sensor reads (1..14"},
      {{{}, {}, 1290.0, 1300.0, {}, {}}, nullptr},
      {{{}, {}, 2990.0, 3100.0, {}, {}}, "outside what the TDS sensor reads"},
  };
  for (const auto& c : cases) {
    Rig r(cfg);
    r.start();
    const auto res = r.c.set_band(r.now, c.change);
    if (c.error == nullptr) {
      EXPECT_TRUE(res.ok) << res.error;
    } else {
      EXPECT_FALSE(res.ok);
      EXPECT_NE(res.error.find(c.error), std::string::npos) << res.error;
    }
  }
}

TEST(Commands, PersistentRevisionMovesWithEveryDose) {
  Rig r;
  r.start();
  r.run_s(10);
  const auto rev = r.c.persistent_revision();
  auto ok = r.c.manual_dose(r.now, Pump::ph_up, 100);
  ASSERT_TRUE(ok.ok);
  EXPECT_GT(r.c.persistent_revision(), rev);
}

}  // namespace
}  // namespace hydro::core
