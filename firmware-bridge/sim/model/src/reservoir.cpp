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

constexpr double kCarbonatePka = 6.35;  // CO2/HCO3-, 25 degC

void check_grow(const ReservoirParams& p) {
  const auto& g = p.grow;
  if (const auto a = p.fresh_water.alkalinity_meq_per_l)
    require(std::isfinite(*a) && *a >= 0.0 && *a <= 50.0, "supply alkalinity_meq_per_l must be within 0..50");
  require(std::isfinite(g.co2_exchange_per_h) && g.co2_exchange_per_h >= 0.0, "co2_exchange_per_h must be >= 0");
  if (const auto& c = g.crop) {
    require(std::isfinite(c->water_l_per_day) && c->water_l_per_day >= 0.0, "crop water_l_per_day must be >= 0");
    require(std::isfinite(c->base_mmol_per_day), "crop base_mmol_per_day must be finite");
    require(std::isfinite(c->uptake_ratio) && c->uptake_ratio >= 0.0 && c->uptake_ratio <= 10.0,
            "crop uptake_ratio must be within 0..10");
    require(std::isfinite(c->growth_days) && c->growth_days >= 0.0, "crop growth_days must be >= 0");
    require(c->seedling_size > 0.0 && c->seedling_size < 0.5, "crop seedling_size must be within 0..0.5");
    require(c->light_hours > 0.0 && c->light_hours <= 24.0, "crop light_hours must be within 0..24");
    require(c->night_rate >= 0.0 && c->night_rate <= 1.0, "crop night_rate must be within 0..1");
  }
  require(!g.thermal.enabled || g.thermal.dpka_per_c.size() == p.buffers.size(),
          "thermal dpka_per_c needs one value per buffer group");
  for (const auto& ml : g.bottle_ml)
    require(!ml || (std::isfinite(*ml) && *ml >= 0.0), "bottle_ml must be >= 0");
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
  check_grow(params_);
  species_ = params_.buffers;
  supply_buffers_ = params_.buffers;
  if (const auto alkalinity = params_.fresh_water.alkalinity_meq_per_l) {
    // Bicarbonate at the supply's pH: alkalinity = C Ka / (Ka + h), so the
    // carbonate total is C = A (1 + h / Ka).
    const double h = std::pow(10.0, -params_.fresh_water.ph);
    const double ka = std::pow(10.0, -kCarbonatePka);
    for (auto& b : supply_buffers_) b.mol_per_l = 0.0;
    supply_buffers_.push_back({kCarbonatePka, *alkalinity * 1e-3 * (1.0 + h / ka)});
    species_.push_back({kCarbonatePka, 0.0});
  }
  fresh_strong_base_mol_per_l_ = strong_base_for_ph(params_.fresh_water.ph, supply_buffers_);
  bottle_ml_ = params_.grow.bottle_ml;
  fill(ph, tds_ppm, volume_l);
}

void Reservoir::fill(double ph, double tds_ppm, double volume_l) {
  strong_base_mol_ = 0.0;
  solids_mg_ = 0.0;
  buffer_mol_.assign(species_.size(), 0.0);
  set_volume_l(volume_l);
  // The nutrient buffers as fitted; the supply water's own carbonate, since
  // the tank is filled with it.
  for (std::size_t i = 0; i < params_.buffers.size(); ++i) buffer_mol_[i] = params_.buffers[i].mol_per_l * volume_l_;
  for (std::size_t i = params_.buffers.size(); i < species_.size(); ++i)
    buffer_mol_[i] = supply_buffers_[i].mol_per_l * volume_l_;
  set_tds_ppm(tds_ppm);
  set_ph(ph);
}

void Reservoir::refill(double ph, double tds_ppm, double volume_l) {
  // Checked on a copy so a bad value leaves the tank as it was.
  Reservoir next = *this;
  next.fill(ph, tds_ppm, volume_l);
  *this = std::move(next);
}

void Reservoir::set_temperature_c(double mean_c) {
  require(std::isfinite(mean_c) && mean_c >= -10.0 && mean_c <= 60.0,
          "temperature_c must be within -10..60, got " + std::to_string(mean_c));
  mean_temperature_c_ = mean_c;
  const auto now = bulk();  // the probe's water is at the same temperature
  for (std::size_t i = 0; i < probe_.buffers.size(); ++i) probe_.buffers[i].pka = now.buffers[i].pka;
}

double Reservoir::temperature_c() const {
  return water_temperature_c(params_.grow.thermal, mean_temperature_c_, time_s_);
}

bool Reservoir::bottle_dry(Channel pump) const {
  const auto i = index(pump);
  return faults_.bottle_empty[i] || (bottle_ml_[i] && *bottle_ml_[i] <= 0.0);
}

void Reservoir::refill_bottle(Channel pump, std::optional<double> ml) {
  require(pump != Channel::water, "the water pump has no bottle");
  require(!ml || (std::isfinite(*ml) && *ml >= 0.0 && *ml <= 1e6),
          "bottle ml must be within 0..1000000, got " + std::to_string(ml.value_or(0.0)));
  bottle_ml_[index(pump)] = ml;
}

void Reservoir::set_pump(Channel pump, bool on) { pumps_on_[index(pump)] = on; }

Reservoir::Concentrations Reservoir::bulk() const {
  Concentrations c;
  c.strong_base_mol_per_l = strong_base_mol_ / volume_l_;
  c.buffers = species_;
  for (std::size_t i = 0; i < c.buffers.size(); ++i) c.buffers[i].mol_per_l = buffer_mol_[i] / volume_l_;
  if (const auto& th = params_.grow.thermal; th.enabled) {
    const double dt_c = temperature_c() - 25.0;
    for (std::size_t i = 0; i < c.buffers.size(); ++i)
      c.buffers[i].pka += (i < th.dpka_per_c.size() ? th.dpka_per_c[i] : th.carbonate_dpka_per_c) * dt_c;
  }
  c.solids_mg_per_l = solids_mg_ / volume_l_;
  return c;
}

double Reservoir::ph() const {
  const auto c = bulk();
  return equilibrium_ph(c.strong_base_mol_per_l, c.buffers);
}

double Reservoir::probe_ph() const { return equilibrium_ph(probe_.strong_base_mol_per_l, probe_.buffers); }

void Reservoir::add_liquid(double volume_l, double strong_base_mol_per_l, double solids_mg_per_l,
                           const std::vector<BufferSpecies>* buffers) {
  strong_base_mol_ += strong_base_mol_per_l * volume_l;
  solids_mg_ += solids_mg_per_l * volume_l;
  if (buffers)
    for (std::size_t i = 0; i < buffer_mol_.size(); ++i) buffer_mol_[i] += (*buffers)[i].mol_per_l * volume_l;
  volume_l_ += volume_l;
}

void Reservoir::crop_step(const Crop& crop, double dt_s) {
  // The plants drink water and take solids at uptake_ratio x bulk; the
  // other ions they take are charge balanced except for the base flux.
  const double base_mol = reservoir::crop_base_mol(crop, time_s_, dt_s);
  strong_base_mol_ += base_mol;
  crop_base_mol_ += base_mol;
  const double room = volume_l_ - params_.min_volume_l;
  if (room <= 0.0) return;
  const double uptake_l = std::min(params_.uptake_l_per_h * dt_s / 3600.0 + crop_water_l(crop, time_s_, dt_s), room);
  solids_mg_ = std::max(0.0, solids_mg_ - crop.uptake_ratio * solids_mg_ / volume_l_ * uptake_l);
  volume_l_ -= uptake_l;
}

void Reservoir::co2_step(double dt_s) {
  // The supply's carbonate (the last group): its CO2(aq) share relaxes
  // towards equilibrium with the air; the bicarbonate stays.
  const std::size_t i = species_.size() - 1;
  const auto c = bulk();
  const double h = std::pow(10.0, -equilibrium_ph(c.strong_base_mol_per_l, c.buffers));
  const double ka = std::pow(10.0, -c.buffers[i].pka);
  const double co2_mol_per_l = buffer_mol_[i] / volume_l_ * h / (ka + h);
  const double lost = (co2_mol_per_l - kCo2AirMolPerL) * (1.0 - std::exp(-params_.grow.co2_exchange_per_h * dt_s / 3600.0));
  buffer_mol_[i] = std::max(0.0, buffer_mol_[i] - lost * volume_l_);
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
    double dv = params_.dosing_pump_l_per_h * dt_h;
    if (auto& left_ml = bottle_ml_[i]) {
      // A finite bottle delivers what is left, then nothing.
      dv = std::min(dv, *left_ml / 1000.0);
      *left_ml = std::max(0.0, *left_ml - dv * 1000.0);
    }
    // Concentrates are made with deionised water: they carry no buffer.
    add_liquid(dv, bottles[i]->strong_base_mol_per_l, bottles[i]->solids_mg_per_l, nullptr);
    delivered_l_[i] += dv;
  }
  if (pumps_on_[index(Channel::water)] && !faults_.supply_empty) {
    const double dv = params_.water_pump_l_per_h * dt_h;
    add_liquid(dv, fresh_strong_base_mol_per_l_, params_.fresh_water.tds_ppm, &supply_buffers_);
    delivered_l_[index(Channel::water)] += dv;
  }

  if (params_.fresh_water.alkalinity_meq_per_l && params_.grow.co2_exchange_per_h > 0.0) co2_step(dt_s);
  const double room = volume_l_ - params_.min_volume_l;
  if (const auto& crop = params_.grow.crop) {
    crop_step(*crop, dt_s);
    volume_l_ -= std::min(params_.evaporation_l_per_h * dt_h, volume_l_ - params_.min_volume_l);
  } else if (room > 0.0) {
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
  for (std::size_t i = 0; i < probe_.buffers.size(); ++i) {
    probe_.buffers[i].mol_per_l += alpha * (target.buffers[i].mol_per_l - probe_.buffers[i].mol_per_l);
    probe_.buffers[i].pka = target.buffers[i].pka;  // the probe's water is at the same temperature
  }
  time_s_ += dt_s;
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
  const auto species = bulk().buffers;
  for (std::size_t i = 0; i < buffer_mol_.size(); ++i) {
    const double ka = std::pow(10.0, -species[i].pka);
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
