#pragma once
// What hydrod has learned about this reservoir's response to its pumps, and
// how a dose is shaped by it (docs/control.md, "Adaptive dosing"). Pure: the
// controller hands in the dose history and the present reading.
//
// Every automatic dose is an experiment: the settled reading after the mixing
// wait says how far it moved pH (pH Up / pH Down) or TDS (AB mix). pH follows
// the charge balance of the solution, so a pH dose is modelled as strong base
// (or acid) added to water holding weak buffer acids:
//     ms = V * (cb(pH_after; c) - cb(pH_before; c)) / q       (pH Up; pH Down: -)
// cb(pH; c) = Kw/[H+] - [H+] + c * sum_i C_i Ka_i / (Ka_i + [H+])  (mol/L)
// with the buffer shape C_i, pKa_i of a typical nutrient solution (organic
// acids, carbonate, phosphate, ammonium: the Table II calibration), c the
// unknown buffer strength of this reservoir and q the unknown mol of base per
// ms of this pump and bottle. AB mix: ppm = g * ms / V. The unknowns get a
// posterior over a fixed grid (prior: a typical reservoir; likelihood: every
// recorded dose), so each dose is planned from the whole distribution: the
// median lands on the band centre and the far edge is kept at the model's
// uncertainty.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "hydro/core/config.hpp"

namespace hydro::core {

// How far inside the band a reading must be before adaptive dosing calls it
// there: a pH probe drifts by about 0.1 between calibrations, so a reading in
// the band's outer margin may be a reservoir outside it. Readings there get a
// trim dose towards the centre, and no dose aims beyond the far edge less
// this margin (and the probe's noise).
double ph_edge_margin(const Band& b);
double ph_far_guard(const Band& b);
double tds_far_guard(const Band& b);

// One automatic dose and what it did. pH for pH Up/Down, ppm for AB mix.
struct DoseObservation {
  double before = 0;  // settled reading the dose was decided on
  double after = 0;   // settled reading after the mixing wait
  int pulse_ms = 0;
  double volume_l = 0;      // reservoir volume at the dose
  std::int64_t wall_ms = 0;  // when it was measured
  // Measured before the tank was last refilled: it still tells the bottle's
  // strength (a property of the bottle and pump, not of the water), but only
  // roughly the buffer of the new water (kRefillBufferSpread).
  bool previous_tank = false;
  // PersistentState::water_l when it was dosed: the top-ups since then
  // dilute what it showed of the buffer (Forgetting).
  double water_l = 0;
};
inline constexpr int kDosingPumpCount = 3;           // ph_up, ph_down, ab_mix
inline constexpr std::size_t kMaxObservations = 12;  // newest kept per pump
bool is_dosing_pump(Pump p);
// The learned state persisted with the core state: the dose history itself
// (the posterior is recomputed from it, so a restart loses nothing).
struct ResponseState {
  std::array<std::vector<DoseObservation>, kDosingPumpCount> doses;
};

// The tank was emptied and refilled: what the doses showed of the bottles
// stays (AB mix: all of it, ppm per ms per litre is the bottle's), what the
// pH doses showed of the buffer becomes a prior for the new water's buffer.
void forget_tank(ResponseState& state);
// How far the new water's buffer may lie from the old one's (1 sigma, as a
// factor): the same supply water and nutrient recipe, another batch.
inline constexpr double kRefillBufferSpread = 1.3;

// Checks one persisted observation for `pump`; the reason, or nullopt.
std::optional<std::string> validate_observation(Pump pump, const DoseObservation& o);

// A dose as the model would plan it.
struct ShapedDose {
  double pulse_ms = 0;     // before caps
  double predicted = 0;    // median reading after this dose
  double low = 0, high = 0;  // central 95 % of the prediction
  bool far_edge_limited = false;  // cut so that the far edge is not crossed
  double far = 0;                 // the (guarded) far edge it was shaped against
  double target = 0;              // where its median was aimed
};

// The learned response at one operating point, for status and telemetry.
struct ResponseSummary {
  int doses = 0;                // observations the posterior rests on
  double per_ms = 0;            // median pH (or ppm) change per ms at this point
  double uncertainty_pct = 0;   // half the central 68 % interval, relative to per_ms
  double at = 0;                // the reading it is given for
  double volume_l = 0;
};

// The prior: a typical reservoir (the paper's) with pumps of these flows, and
// how many times weaker or stronger than it this one may respond before any
// dose has been seen (~2 sigma). It sets how bold the first dose is.
// A bottle the grower knows (dosing.pumps.<pump>.bottle) centres its pump's
// prior on that strength, `spread` wide, instead (the buffer stays unknown).
// How much an older dose still counts (docs/control.md, "Drift"): the
// reservoir changes under the doses, so each one's likelihood is weighted by
// exp(-age / memory_days - litres topped up since / tank_l) (pH pumps; AB
// mix by its age alone: its ppm per ms is the bottle's). memory_days 0:
// every dose counts in full (no clock).
struct Forgetting {
  std::int64_t now_ms = 0;
  double memory_days = 0;
  double water_l = 0;  // PersistentState::water_l now
  double tank_l = 20;
};
struct ResponsePrior {
  std::array<double, kDosingPumpCount> ml_per_s{55.6, 55.6, 55.6};
  double spread = 4.0;
  std::array<std::optional<KnownBottle>, kDosingPumpCount> bottle{};
  Forgetting forgetting{};
};

// The posterior of one dosing pump given the learned state (pH pumps share
// what they have shown about the buffer).
class PumpResponse {
 public:
  PumpResponse(Pump pump, const ResponseState& state, const ResponsePrior& prior);

  // The dose from `now` (pH or ppm) that puts the median prediction on
  // `target` and keeps `far` uncrossed with probability 1 - risk
  // (pulse_ms and far_edge_limited only: predict() gives the rest).
  [[nodiscard]] ShapedDose shape(double now, double target, double far, double volume_l,
                                 double risk = kFarEdgeRisk) const;
  // The prediction (median, 95 %) for a given dose.
  [[nodiscard]] ShapedDose predict(double now, double pulse_ms, double volume_l) const;
  // The reading a dose reaches with probability q or less (in the pump's
  // direction): q = 0.999 is about the furthest the model thinks possible.
  [[nodiscard]] double reach(double now, double pulse_ms, double volume_l, double q) const {
    return quantile_after(now, pulse_ms, volume_l, q);
  }
  // The chance that `pulse_ms` from `now` moves the reading past `far`.
  [[nodiscard]] double crossing_risk(double now, double pulse_ms, double far, double volume_l) const;
  [[nodiscard]] ResponseSummary summary(double at, double volume_l) const;
  [[nodiscard]] int doses() const { return doses_; }

  struct Basis { double w, b, wd, bd; };  // cb = w + c b, dcb/dpH = wd + c bd

 private:
  struct Point {
    double inv_q;  // ms per (mol/L of strong base per litre); AB: ms per ppm per litre
    double c;      // buffer strength (pH pumps); unused for AB
    double w;      // posterior weight, normalised
  };
  struct Ends { double from, to; Basis a, b; };
  // The grid and its log weights for a pH pump (points_ and log_w).
  void init_ph(const ResponseState& state, const ResponsePrior& prior, double sigma,
               std::vector<double>& log_w);
  [[nodiscard]] Ends ends(double from, double to) const;
  [[nodiscard]] double ms_to(const Point& p, const Ends& e, double volume_l) const;
  [[nodiscard]] double quantile_ms(double from, double to, double volume_l, double q) const;
  [[nodiscard]] double quantile_after(double from, double pulse_ms, double volume_l, double q) const;

  Pump pump_;
  int doses_ = 0;
  std::vector<Point> points_;
};

}  // namespace hydro::core
