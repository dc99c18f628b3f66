#pragma once
// The paper's nutrient reservoir as a pure model: no I/O, no clock. The owner
// switches pumps and advances time with step(dt_s). Equations and calibration:
// docs/reservoir-model.md.
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

#include "hydro/protocol/codec.h"
#include "hydro/reservoir/chemistry.hpp"
#include "hydro/reservoir/grow.hpp"

namespace hydro::reservoir {

// The pumps are the relay channels of the serial protocol's table
// (commands.def): protocol::Channel names them, protocol::name spells them.
using protocol::Channel;
inline constexpr std::size_t kChannelCount = protocol::kChannelCount;

// What one dosing bottle holds.
struct Concentrate {
  double strong_base_mol_per_l;  // > 0 base (pH Up), < 0 acid (pH Down)
  double solids_mg_per_l;
};

struct FreshWater {
  double ph = 7.2;
  double tds_ppm = 120.0;
  // nullopt: the supply carries the reservoir's own buffer (the Table II
  // fit). Else it carries only this alkalinity, as bicarbonate (a carbonate
  // group of its own, pKa 6.35, which exchanges CO2 with the air), and the
  // nutrient buffers come from the first fill alone.
  std::optional<double> alkalinity_meq_per_l;
};

// Defaults are the Table II calibration (docs/reservoir-model.md).
struct ReservoirParams {
  double capacity_l = 25.0;             // the paper's bucket
  double dosing_pump_l_per_h = 200.0;   // Table I: pH and nutrient pumps
  double water_pump_l_per_h = 360.0;    // Table I: water pump
  FreshWater fresh_water{};
  // Weak acid groups per litre of water (reservoir and supply alike), pKa
  // fixed at organic acids, carbonic acid, phosphate and ammonium, totals
  // fitted to Table II (docs/reservoir-model.md).
  std::vector<BufferSpecies> buffers = {{4.76, 3.38e-3}, {6.35, 2.76e-3}, {7.20, 1.26e-3}, {9.25, 6.12e-3}};
  // About 1 M base / acid. The paper's TDS figures show no TDS from pH
  // dosing, so the pH bottles carry no solids; AB gives ~0.24 ppm/ms in 20 L.
  Concentrate ph_up{1.053, 0.0};
  Concentrate ph_down{-0.995, 0.0};
  Concentrate ab_mix{0.0016, 86'800.0};
  double evaporation_l_per_h = 0.01;  // removes pure water
  double uptake_l_per_h = 0.03;       // removes solution at bulk composition
  double mix_tau_s = 10.0;            // bulk -> probe first-order lag
  double min_volume_l = 1.0;          // losses stop here (the tank is never pumped dry)
  GrowParams grow{};                  // a crop cycle (grow.hpp); the defaults add nothing
};

// How another reservoir differs from the calibration: factors on the fitted
// values (mega-sim --buffer-scale, --ph-up-strength, ...; control-bench's
// plant variations). 1 everywhere is the Table II reservoir.
struct Strengths {
  double buffer_scale = 1.0;      // every buffer total (reservoir and supply water)
  double ph_up_strength = 1.0;    // the pH Up bottle's base
  double ph_down_strength = 1.0;  // the pH Down bottle's acid
  double ab_strength = 1.0;       // the AB concentrate (its solids and its base)
};
// Throws std::invalid_argument on a factor that is negative, not finite, or
// 0 for a bottle (an empty bottle is a fault, not a strength).
[[nodiscard]] ReservoirParams with_strengths(ReservoirParams params, const Strengths& strengths);

// Litres of each bottle that take the well-mixed bulk exactly to a state:
// the charge balance solved for the dose (closed form; docs/reservoir-model.md).
struct BottleDose {
  double ph_up_l = 0.0;
  double ph_down_l = 0.0;
  double ab_mix_l = 0.0;
};

struct Faults {
  bool supply_empty = false;
  std::array<bool, 3> bottle_empty{};  // ph_up, ph_down, ab_mix (the dosing channels)
};

class Reservoir {
 public:
  // Starts fully mixed at the given state. Throws std::invalid_argument on
  // a value outside what the model can represent.
  Reservoir(ReservoirParams params, double ph, double tds_ppm, double volume_l);

  void set_pump(Channel pump, bool on);
  [[nodiscard]] bool pump_on(Channel pump) const { return pumps_on_[index(pump)]; }
  void set_faults(const Faults& faults) { faults_ = faults; }
  [[nodiscard]] const Faults& faults() const { return faults_; }

  void step(double dt_s);
  // Simulated time since construction, the sum of the steps.
  [[nodiscard]] double time_s() const { return time_s_; }

  // The water's mean temperature (the thermal model swings about it).
  void set_temperature_c(double mean_c);
  [[nodiscard]] double temperature_c() const;

  // Remaining mL in a dosing bottle; nullopt: endless (GrowParams::bottle_ml).
  [[nodiscard]] std::optional<double> bottle_ml(Channel pump) const { return bottle_ml_[index(pump)]; }
  // Empty by the fault or run dry.
  [[nodiscard]] bool bottle_dry(Channel pump) const;
  void refill_bottle(Channel pump, std::optional<double> ml);
  // The tank dumped and filled afresh with supply water and nutrients: as
  // constructed, at this state.
  void refill(double ph, double tds_ppm, double volume_l);

  // Operator overrides: the reservoir is now like this, fully mixed.
  void set_ph(double ph);
  void set_tds_ppm(double tds_ppm);
  void set_volume_l(double volume_l);

  [[nodiscard]] double ph() const;  // well-mixed bulk
  [[nodiscard]] double tds_ppm() const { return solids_mg_ / volume_l_; }
  [[nodiscard]] double volume_l() const { return volume_l_; }
  [[nodiscard]] double probe_ph() const;  // what the probe sees (lagged)
  [[nodiscard]] double probe_tds_ppm() const { return probe_.solids_mg_per_l; }
  // Liquid a pump actually moved (zero while its source is empty), and what
  // spilled over the rim.
  [[nodiscard]] double delivered_l(Channel pump) const { return delivered_l_[index(pump)]; }
  [[nodiscard]] double overflow_l() const { return overflow_l_; }
  // The crop's base flux added up (mol; < 0: acid): with the top-ups'
  // alkalinity, what a controller had to neutralise.
  [[nodiscard]] double crop_base_mol() const { return crop_base_mol_; }
  [[nodiscard]] const ReservoirParams& params() const { return params_; }

  // The smallest dose that brings the bulk to tds_ppm (AB mix, none if it is
  // already there or above: nothing here lowers TDS) and then to ph (pH Up or
  // pH Down, counting the AB concentrate's own base). Dilution by the doses
  // themselves is included; losses and the probe lag are not.
  [[nodiscard]] BottleDose dose_to(double ph, double tds_ppm) const;

 private:
  struct Concentrations {
    double strong_base_mol_per_l = 0.0;
    std::vector<BufferSpecies> buffers;
    double solids_mg_per_l = 0.0;
  };
  static std::size_t index(Channel pump) { return static_cast<std::size_t>(pump); }
  [[nodiscard]] Concentrations bulk() const;
  void fill(double ph, double tds_ppm, double volume_l);
  void add_liquid(double volume_l, double strong_base_mol_per_l, double solids_mg_per_l,
                  const std::vector<BufferSpecies>* buffers);
  void scale_amounts(double factor);
  void crop_step(const Crop& crop, double dt_s);
  void co2_step(double dt_s);

  ReservoirParams params_;
  double volume_l_;
  double strong_base_mol_ = 0.0;
  std::vector<double> buffer_mol_;
  double solids_mg_ = 0.0;
  double fresh_strong_base_mol_per_l_ = 0.0;
  // Buffer groups: params_.buffers, then the supply's carbonate if it has
  // an alkalinity. What a litre of supply water carries of each.
  std::vector<BufferSpecies> species_;
  std::vector<BufferSpecies> supply_buffers_;
  double time_s_ = 0.0;
  double mean_temperature_c_ = 25.0;
  std::array<std::optional<double>, 3> bottle_ml_{};
  Concentrations probe_;
  std::array<bool, kChannelCount> pumps_on_{};
  std::array<double, kChannelCount> delivered_l_{};
  double overflow_l_ = 0.0;
  double crop_base_mol_ = 0.0;
  Faults faults_{};
};

}  // namespace hydro::reservoir
