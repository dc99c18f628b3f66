#include "hydro/reservoir/reservoir.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace hydro::reservoir {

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

ReservoirParams with_strengths(ReservoirParams params, const Strengths& strengths) {
  auto factor = [](double x, bool zero_ok, const char* name) {
    require(std::isfinite(x) && (zero_ok ? x >= 0.0 : x > 0.0),
            std::string(name) + (zero_ok ? " must be >= 0" : " must be > 0") + ", got " + std::to_string(x));
    return x;
  };
  const double buffers = factor(strengths.buffer_scale, true, "buffer_scale");
  for (auto& b : params.buffers) b.mol_per_l *= buffers;
  const double up = factor(strengths.ph_up_strength, false, "ph_up_strength");
  params.ph_up.strong_base_mol_per_l *= up;
  params.ph_up.solids_mg_per_l *= up;
  const double down = factor(strengths.ph_down_strength, false, "ph_down_strength");
  params.ph_down.strong_base_mol_per_l *= down;
  params.ph_down.solids_mg_per_l *= down;
  const double ab = factor(strengths.ab_strength, false, "ab_strength");
  params.ab_mix.strong_base_mol_per_l *= ab;
  params.ab_mix.solids_mg_per_l *= ab;
  return params;
}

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

void Reservoir::set_pump(Channel pump, bool on) { pumps_on_[index(pump)] = on; }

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
  if (pumps_on_[index(Channel::water)] && !faults_.supply_empty) {
    const double dv = params_.water_pump_l_per_h * dt_h;
    add_liquid(dv, fresh_strong_base_mol_per_l_, params_.fresh_water.tds_ppm, 1.0);
    delivered_l_[index(Channel::water)] += dv;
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

BottleDose Reservoir::dose_to(double ph, double tds_ppm) const {
  check_ph(ph);
  check_tds(tds_ppm);
  // At the target [H+] = h the balance needs n_b = W V + A with W = Kw/h - h
  // and A = sum n_i Ka_i / (Ka_i + h): the buffer amounts do not change with
  // a dose (concentrates carry none), so after v litres of bottles with base
  // c the missing base is W (V + v) + A - n_b - c v. Each dose dilutes what
  // the other one did; alternating the two closed-form solutions converges
  // in a few rounds (the pH dose is a fraction of a percent of the volume).
  const double h = std::pow(10.0, -ph);
  const double w = std::pow(10.0, -kWaterPkw) / h - h;
  double a = 0.0;
  for (std::size_t i = 0; i < buffer_mol_.size(); ++i) {
    const double ka = std::pow(10.0, -params_.buffers[i].pka);
    a += buffer_mol_[i] * ka / (ka + h);
  }
  const Concentrate& ab = params_.ab_mix;
  BottleDose dose;
  for (int round = 0; round < 50; ++round) {
    const BottleDose before = dose;
    // TDS: (m + s_ab v_ab + s_ph v_ph) / (V + v_ab + v_ph) = T, only upwards.
    const double ph_l = dose.ph_up_l + dose.ph_down_l;
    const double ph_mg = params_.ph_up.solids_mg_per_l * dose.ph_up_l + params_.ph_down.solids_mg_per_l * dose.ph_down_l;
    const double short_mg = tds_ppm * (volume_l_ + ph_l) - solids_mg_ - ph_mg;
    dose.ab_mix_l = short_mg > 0.0 && ab.solids_mg_per_l > tds_ppm ? short_mg / (ab.solids_mg_per_l - tds_ppm) : 0.0;
    // pH, counting the AB concentrate's own base.
    const double volume_l = volume_l_ + dose.ab_mix_l;
    const double missing_mol = w * volume_l + a - strong_base_mol_ - ab.strong_base_mol_per_l * dose.ab_mix_l;
    const Concentrate& bottle = missing_mol > 0.0 ? params_.ph_up : params_.ph_down;
    const double gain = bottle.strong_base_mol_per_l - w;  // net base per litre of bottle
    require(missing_mol == 0.0 || (missing_mol > 0.0) == (gain > 0.0),
            "no bottle can reach pH " + std::to_string(ph));
    const double litres = missing_mol == 0.0 ? 0.0 : missing_mol / gain;
    dose.ph_up_l = missing_mol > 0.0 ? litres : 0.0;
    dose.ph_down_l = missing_mol < 0.0 ? litres : 0.0;
    if (std::abs(dose.ab_mix_l - before.ab_mix_l) + std::abs(litres - before.ph_up_l - before.ph_down_l) < 1e-15) break;
  }
  return dose;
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
