#pragma once
// One closed-loop run on a virtual clock (hydro::bench_loop): hydrod's real
// Controller, with a given config and dose function (the config's FIS or a
// baseline rule), doses the real reservoir model (hydro::sim_plant,
// mega-sim's plant without simavr) through readings taken the way the
// firmware takes them. control-bench runs it for every policy and plant;
// `hydroctl fis tune` runs it on the plant it fitted to a history. Pure: no
// simavr, no sockets, no wall clock, so a run is a function of its arguments.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "hydro/config/hydrod.hpp"
#include "hydro/core/controller.hpp"
#include "hydro/reservoir/reservoir.hpp"

namespace hydro::bench {

// ---- plants and starts ----

struct StartSpec {
  double ph = 6.0;
  double tds_ppm = 1000.0;
  std::string label;  // "table2 exp 6", "grid", "random"
};

// A crop cycle (control-bench --grow, docs/performance.md): the model's crop
// terms (reservoir::GrowParams: the crop, the water temperature, finite
// bottles, an ageing probe), the supply water and a refill.
struct GrowSpec {
  reservoir::GrowParams params;
  std::optional<double> supply_alkalinity_meq_per_l;  // nullopt: the supply carries the reservoir's buffer
  double temperature_c = 22.0;                        // mean water temperature
  // The tank dumped and refilled with new water on this day; the grower
  // tells hydrod (`hydroctl tune reset --refill`).
  struct Refill {
    double day;
    StartSpec fill;
  };
  std::optional<Refill> refill;
};

// One reservoir a grower might have: the Table II fit with factors, plus the
// probe and mixing a real tank adds.
struct PlantSpec {
  std::string name;                 // "calibrated", "buffer x0.25", "random 17", ...
  reservoir::Strengths strengths;   // buffers and bottles x the fit
  double volume_l = 20.0;
  double mix_tau_s = 10.0;          // bulk -> probe lag (mega-sim --mix-tau-s)
  // Gaussian sigma per ADC conversion and per echo (mega-sim --noise-mv,
  // --noise-echo-us). A real probe is never perfectly still: with no noise
  // the median of 9 conversions repeats one count for ever, and hydrod's
  // stuck-sensor check (pH within 0.001 for 30 min) faults the probe.
  double noise_mv = 3.0;
  double noise_echo_us = 10.0;
  double ph_offset = 0.0;           // probe offset: the controller reads pH - offset
  std::optional<GrowSpec> grow;     // a crop cycle; nullopt: the first tank alone
};

struct RunSpec {
  PlantSpec plant;
  StartSpec start;
  std::uint64_t seed = 1;  // sensor noise
  // The tank this rack dosed before it was emptied and refilled (same plant:
  // the same supply water and bottles). The run starts with what the
  // controller learned there, after the refill reset (core::forget_tank),
  // and nothing else. Such runs are reported apart (Table II after a
  // refill), never in the headline figures, which start with nothing learned.
  std::optional<StartSpec> previous_tank;
};

// ---- one run ----

struct RunOptions {
  double duration_s = 7200.0;  // the paper's timing, judged at 2 h
  // hydrod ticks every 100 ms; 0 ticks at every READ instead. Nothing the
  // controller waits for (mixing, recheck) can lead to a decision before the
  // next reading, so the runs are the same (checked on the regression set)
  // at a twentieth of the cost.
  int tick_ms = 0;
  bool trace = false;  // keep every cycle event (RunResult::events)
};

struct DoseRecord {
  double t_s;
  core::Pump pump;
  int pulse_ms;
  double ph_before;  // bulk, at the decision
};

// What a grow is judged by (RunResult::grow): the well-mixed bulk at every
// reading, time weighted.
struct GrowPoint {
  double t_s, ph, tds_ppm;
};
struct GrowResult {
  double days = 0.0;
  double judged_s = 0.0, ph_in_band_s = 0.0;
  double tds_judged_s = 0.0, tds_in_band_s = 0.0;  // TDS above the band's top is not judged: nothing lowers it
  double ph_sq_dev_s = 0.0;          // integral of (pH - band centre)^2 dt
  double worst_excursion_ph = 0.0;   // furthest past either edge (not while a fresh fill comes in)
  double ph_up_ms = 0.0, ph_down_ms = 0.0;
  // The model's minimum: the exact dose to the band centre of each fill
  // (start and refill, where out of band) plus the crop's integrated base
  // flux and the top-ups' alkalinity, on the bottle that neutralises it.
  double min_ph_up_ms = 0.0, min_ph_down_ms = 0.0;
  // Each time a finite bottle ran dry: how long until its pump's no_effect
  // alarm (infinity: none came). The grower refills it an hour after the alarm.
  std::vector<double> bottle_alarm_latency_s;
  int level_high_alarms = 0;  // the policy's doses overfilled the tank (a true alarm)
  int false_alarms = 0;       // every other alarm
  std::vector<std::string> false_alarm_codes;
  std::vector<GrowPoint> trace;          // every 10 minutes, for the plots
};

struct RunResult {
  bool available = true;
  std::optional<int> cycles_to_band;  // dose cycles until pH (and TDS where reachable) in band
  int cycles = 0;                     // dose cycles in the whole run
  bool in_band_end = false;
  bool tds_reachable = true;          // start TDS at or below the band's top
  double overshoot_ph = 0.0;          // worst excursion past the band's far edge (bulk)
  int reversals = 0;                  // pH Up <-> pH Down changes
  double ph_ms = 0.0, ab_ms = 0.0;    // chemical used (pump ms)
  double min_ph_ms = 0.0, min_ab_ms = 0.0;  // the exact dose to the band centre
  int oracle_cycles = 0;              // ceil(minimum / per-dose cap), the best any policy can do
  double end_ph = 0.0, end_tds_ppm = 0.0;  // bulk at the end
  std::vector<DoseRecord> doses;
  std::vector<std::string> alarms;  // "code: message" of every alarm raised, in order
  std::vector<std::string> events;  // with RunOptions::trace: "t_s from -> to: detail"
  std::optional<GrowResult> grow;   // for a plant with a GrowSpec
};

// Runs one plant from one start with this config and dose function.
// Deterministic.
RunResult run_closed_loop(const app::HydrodConfig& config, const core::FisFunction& dose, const RunSpec& run,
                          const RunOptions& options = {});

}  // namespace hydro::bench
