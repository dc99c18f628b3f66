#pragma once
// The pure core of `hydroctl fis tune` (tune_fit.cpp): dose cycles read from
// a history in, a fitted reservoir and a FIS with re-fitted output
// breakpoints out. No I/O and no clock: fis_tune.cpp reads the database and
// writes the config; tests/hydroctl/fis_tune_test.cpp feeds synthetic doses.
//
// 1. Every dose cycle is an experiment: the settled pH and TDS before it, the
//    pump times, the settled pH and TDS after the mixing wait.
// 2. The plant: the reservoir model (hydro::reservoir, docs/reservoir-model.md)
//    with the factors control-bench and mega-sim vary (buffers, pH Up,
//    pH Down, AB strength), least squares on the observed responses.
// 3. The FIS: the pH outputs' breakpoints moved (two factors per output: a
//    scale on every dose, a shape for where doses grow) so that the plain FIS (control.adaptive false) on the fitted
//    plant reaches the band in as few cycles as it can without crossing it,
//    judged by control-bench's closed loop (hydro::bench_loop).
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hydro/config/hydrod.hpp"
#include "hydro/reservoir/reservoir.hpp"

namespace hydro::tune {

// Anything that makes tuning impossible (too few doses, an unusable config);
// the message says what and how much.
class TuneError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// ---- from the history ----

struct Reading {
  std::int64_t t_ms = 0;
  std::optional<double> ph, tds_ppm, volume_l;
};
struct Dose {
  std::string pump;  // "ph_up", "ph_down", "ab_mix", "water"
  int pulse_ms = 0;
  bool done = false;  // only finished doses are known to have run in full
  std::int64_t created_ms = 0, finished_ms = 0;
};

// One dose cycle: what the bulk was, what went in, what it became.
struct Observation {
  double ph_before = 7, tds_before_ppm = 0;
  double ph_up_ms = 0, ph_down_ms = 0, ab_mix_ms = 0;
  double ph_after = 7, tds_after_ppm = 0;
  double volume_l = 20;
};

// Cuts the history into cycles (doses that follow each other within a few
// seconds) and reads the settled pH/TDS just before the first dose and in the
// first seconds after the mixing wait (mix_s after the last dose finished).
// Cycles with a water dose, an unfinished dose or no readings around them
// are left out. Readings and doses in time order.
std::vector<Observation> observations(const std::vector<Reading>& readings, const std::vector<Dose>& doses,
                                      double mix_s, double default_volume_l);

// ---- the plant ----

struct FittedPlant {
  reservoir::Strengths strengths;
  double volume_l = 20;
  int ph_up_cycles = 0, ph_down_cycles = 0, ab_cycles = 0;  // observations behind each factor
  double rms_ph = 0, rms_tds_ppm = 0;                        // residuals of the fit
};

// What the model predicts for one observation's doses on a plant.
struct Prediction {
  double ph = 0, tds_ppm = 0;
};
Prediction predict(const reservoir::Strengths& s, const Observation& o);

// Needs at least kMinPhCycles cycles with a pH dose; a bottle with no dose
// keeps its factor 1 (the calibration), as does AB without an AB dose.
inline constexpr int kMinPhCycles = 2;
FittedPlant fit_plant(const std::vector<Observation>& obs);  // throws TuneError

// ---- the FIS ----

// What a set of runs on the fitted plant gave (plain FIS, the config's caps
// and timing).
struct Figures {
  int runs = 0;
  int in_band = 0;          // in band at the end
  int cycles_total = 0;     // dose cycles to the band, summed over the runs that got there
  int cycles_max = 0;
  int reversal_runs = 0;    // runs with a pH Up <-> pH Down change
  int overshoot_runs = 0;   // runs that crossed the band's far edge
  double overshoot_max_ph = 0;
};

// Per pH output: its breakpoints above the universe's minimum (sorted), before and after.
struct OutputTuning {
  std::string output;  // "ph_up", "ph_down"
  bool tuned = false;  // false: no dose of that bottle in the history
  std::vector<double> knots_before, knots_after;
};

struct TuneOptions {
  double hours = 0.5;                 // length of each run (~25 cycles at the paper's timing)
  std::vector<double> acid_starts{3.0, 4.0, 4.5, 5.0, 5.3};
  std::vector<double> alkaline_starts{6.8, 7.5, 8.5, 9.5, 11.0};
};

struct TuneResult {
  nlohmann::json fis;  // the tuned fis section
  std::vector<OutputTuning> outputs;
  Figures before, after;
};

// `config` is the parsed config the runs use (its band, caps, timing;
// control.adaptive is switched off for them); `fis_json` its fis section
// (the built-in default when the file has none). Throws TuneError.
TuneResult tune_fis(const app::HydrodConfig& config, const nlohmann::json& fis_json, const FittedPlant& plant,
                    const TuneOptions& options = {});

// The figures of a FIS section on the plant, over the options' starts.
Figures evaluate(const app::HydrodConfig& config, const nlohmann::json& fis_json, const FittedPlant& plant,
                 const TuneOptions& options = {});

}  // namespace hydro::tune
