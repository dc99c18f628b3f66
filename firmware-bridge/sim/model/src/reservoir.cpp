#include "hydro/reservoir/reservoir.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace hydro::reservoir {

std::string_view pump_name(Pump pump) {
  switch (pump) {
    case Pump::ph_up: return "ph_up";
    case Pump::ph_down: return "ph_down";
    case Pump::ab_mix: return "ab_mix";
    case Pump::water: return "water";
  }
  return "?";
}

namespace {

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument(what);
}

void check_ph(double ph) {
  require(std::isfinite(ph) && ph >= 0.0 && ph <= 14.0, "ph must be within 0..14, got " + std::to_string(ph));
}
void check_tds(double tds_ppm) {
  require(std::isfinite(tds_ppm) && tds_ppm >= 0.0 && tds_ppm <= 100'000.0,
          "tds_ppm must be within 0..100000, got " + std::to_string(tds_ppm));
}

}  // namespace

Reservoir::Reservoir(ReservoirParams params, double ph, double tds_ppm, double volume_l)
    : params_(std::move(params)), volume_l_(params_.min_volume_l) {
  require(params_.capacity_l > params_.min_volume_l && params_.min_volume_l > 0.0,
          "capacity_l must exceed min_volume_l > 0");
  require(params_.mix_tau_s > 0.0, "mix_tau_s must be > 0");
  require(params_.dosing_pump_l_per_h >= 0.0 && params_.water_pump_l_per_h >= 0.0,
          "pump flows must be >= 0");
  require(params_.evaporation_l_per_h >= 0.0 && params_.uptake_l_per_h >= 0.0, "losses must be >= 0");
  check_ph(params_.fresh_water.ph);
  check_tds(params_.fresh_water.tds_ppm);
  fresh_strong_base_mol_per_l_ = strong_base_for_ph(params_.fresh_water.ph, params_.buffers);
  buffer_mol_.assign(params_.buffers.size(), 0.0);
  set_volume_l(volume_l);
  for (std::size_t i = 0; i < buffer_mol_.size(); ++i) buffer_mol_[i] = params_.buffers[i].mol_per_l * volume_l_;
  set_tds_ppm(tds_ppm);
  set_ph(ph);
}

void Reservoir::set_pump(Pump pump, bool on) { pumps_on_[index(pump)] = on; }

Reservoir::Concentrations Reservoir::bulk() const {
  Concentrations c;
  c.strong_base_mol_per_l = strong_base_mol_ / volume_l_;
  c.buffers = params_.buffers;
  for (std::size_t i = 0; i < c.buffers.size(); ++i) c.buffers[i].mol_per_l = buffer_mol_[i] / volume_l_;
  c.solids_mg_per_l = solids_mg_ / volume_l_;
  return c;
}

double Reservoir::ph() const {
  const auto c = bulk();
  return equilibrium_ph(c.strong_base_mol_per_l, c.buffers);
}

double Reservoir::probe_ph() const { return equilibrium_ph(probe_.strong_base_mol_per_l, probe_.buffers); }

void Reservoir::add_liquid(double volume_l, double strong_base_mol_per_l, double solids_mg_per_l,
                           double buffer_fraction) {
  strong_base_mol_ += strong_base_mol_per_l * volume_l;
  solids_mg_ += solids_mg_per_l * volume_l;
  for (std::size_t i = 0; i < buffer_mol_.size(); ++i)
    buffer_mol_[i] += buffer_fraction * params_.buffers[i].mol_per_l * volume_l;
  volume_l_ += volume_l;
}

void Reservoir::scale_amounts(double factor) {
  strong_base_mol_ *= factor;
  solids_mg_ *= factor;
  for (auto& b : buffer_mol_) b *= factor;
}

void Reservoir::step(double dt_s) {
  require(std::isfinite(dt_s) && dt_s >= 0.0, "step dt_s must be >= 0");
  if (dt_s == 0.0) return;
  const double dt_h = dt_s / 3600.0;

  const std::array<const Concentrate*, 3> bottles = {&params_.ph_up, &params_.ph_down, &params_.ab_mix};
  for (std::size_t i = 0; i < bottles.size(); ++i) {
    if (!pumps_on_[i] || faults_.bottle_empty[i]) continue;
    const double dv = params_.dosing_pump_l_per_h * dt_h;
    // Concentrates are made with deionised water: they carry no buffer.
    add_liquid(dv, bottles[i]->strong_base_mol_per_l, bottles[i]->solids_mg_per_l, 0.0);
    delivered_l_[i] += dv;
  }
  if (pumps_on_[index(Pump::water)] && !faults_.supply_empty) {
    const double dv = params_.water_pump_l_per_h * dt_h;
    add_liquid(dv, fresh_strong_base_mol_per_l_, params_.fresh_water.tds_ppm, 1.0);
    delivered_l_[index(Pump::water)] += dv;
  }

  const double room = volume_l_ - params_.min_volume_l;
  if (room > 0.0) {
    const double uptake_l = std::min(params_.uptake_l_per_h * dt_h, room);
    scale_amounts(1.0 - uptake_l / volume_l_);
    volume_l_ -= uptake_l;
    volume_l_ -= std::min(params_.evaporation_l_per_h * dt_h, volume_l_ - params_.min_volume_l);
  }
  if (volume_l_ > params_.capacity_l) {
    overflow_l_ += volume_l_ - params_.capacity_l;
    scale_amounts(params_.capacity_l / volume_l_);
    volume_l_ = params_.capacity_l;
  }

  const auto target = bulk();
  const double alpha = 1.0 - std::exp(-dt_s / params_.mix_tau_s);
  probe_.strong_base_mol_per_l += alpha * (target.strong_base_mol_per_l - probe_.strong_base_mol_per_l);
  probe_.solids_mg_per_l += alpha * (target.solids_mg_per_l - probe_.solids_mg_per_l);
  for (std::size_t i = 0; i < probe_.buffers.size(); ++i)
    probe_.buffers[i].mol_per_l += alpha * (target.buffers[i].mol_per_l - probe_.buffers[i].mol_per_l);
}

void Reservoir::set_ph(double ph) {
  check_ph(ph);
  strong_base_mol_ = strong_base_for_ph(ph, bulk().buffers) * volume_l_;
  probe_ = bulk();
}

void Reservoir::set_tds_ppm(double tds_ppm) {
  check_tds(tds_ppm);
  solids_mg_ = tds_ppm * volume_l_;
  probe_ = bulk();
}

void Reservoir::set_volume_l(double volume_l) {
  require(std::isfinite(volume_l) && volume_l >= params_.min_volume_l && volume_l <= params_.capacity_l,
          "volume_l must be within " + std::to_string(params_.min_volume_l) + ".." +
              std::to_string(params_.capacity_l) + ", got " + std::to_string(volume_l));
  scale_amounts(volume_l / volume_l_);
  volume_l_ = volume_l;
  probe_ = bulk();
}

}  // namespace hydro::reservoir
