// One run on a virtual clock: the Controller's actions go to the plant the
// way hydrod and the firmware carry them out (PULSE accepted at once, DONE at
// the exact end, STOP switches everything off, READ = per-input median of n
// conversions plus the median of the sonar pings), the events come back at
// hydrod's timing (a READ every sampling.interval_s, a tick every 100 ms).
#include "hydro/bench/loop.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "hydro/protocol/codec.h"
#include "hydro/reservoir/sensors.hpp"
#include "hydro/sim/plant.hpp"

namespace hydro::bench {

namespace {

constexpr std::int64_t kStartWallMs = 1714543200000;  // 2024-05-01T06:00:00Z: a whole day of caps ahead

// The firmware's READ n (firmware-bridge/firmware/src/bridge.cpp): per input
// the median of n conversions, NA near a rail; the sonar's median of the
// pings that echoed, NA without a majority. simavr's ADC converts whole
// millivolts as mV * 1023 / 5000.
core::RawSample read(sim::Plant& plant, double t_s, int samples) {
  namespace limits = protocol::limits;
  core::RawSample raw;
  std::vector<int> counts(static_cast<std::size_t>(samples));
  std::array<std::optional<int>*, 3> out = {&raw.ph_adc, &raw.tds_adc, &raw.temp_adc};
  for (int input = 0; input < 3; ++input) {
    for (auto& c : counts) {
      const auto mv = static_cast<std::uint32_t>(plant.analog_mv(t_s, input) + 0.5);
      c = static_cast<int>(mv * limits::adc_max / static_cast<std::uint32_t>(reservoir::kVccMv));
    }
    std::sort(counts.begin(), counts.end());
    const int median = counts[counts.size() / 2];
    const bool rail = median <= static_cast<int>(limits::adc_rail_margin) ||
                      median >= static_cast<int>(limits::adc_max - limits::adc_rail_margin);
    if (!rail) *out[static_cast<std::size_t>(input)] = median;
  }
  std::vector<int> echoes;
  for (unsigned long ping = 0; ping < limits::sonar_pings; ++ping) {
    const auto e = plant.echo_us(t_s);
    if (e && *e > 0 && *e <= static_cast<double>(limits::sonar_timeout_us)) echoes.push_back(static_cast<int>(*e));
  }
  if (echoes.size() * 2 > limits::sonar_pings) {
    std::sort(echoes.begin(), echoes.end());
    raw.echo_us = echoes[(echoes.size() - 1) / 2];
  }
  return raw;
}

bool ph_in_band(const core::Band& b, double ph) { return ph >= b.ph_min && ph <= b.ph_max; }

// The truth the run is judged by: the well-mixed bulk, not what the probe says.
class Judge {
 public:
  Judge(const core::Band& band, double start_ph, double start_tds) : band_(band), start_ph_(start_ph) {
    tds_reachable_ = start_tds <= band.tds_max_ppm;
    lo_ = hi_ = start_ph;
  }
  [[nodiscard]] bool in_band(const reservoir::Reservoir& r) const {
    const double tds = r.tds_ppm();
    return ph_in_band(band_, r.ph()) && tds >= band_.tds_min_ppm && (tds <= band_.tds_max_ppm || !tds_reachable_);
  }
  void saw(double ph) {
    lo_ = std::min(lo_, ph);
    hi_ = std::max(hi_, ph);
  }
  // Past the far edge: above the band for an acid start, below it for an
  // alkaline one; from inside the band, out of it either way.
  [[nodiscard]] double overshoot() const {
    const double above = std::max(0.0, hi_ - band_.ph_max);
    const double below = std::max(0.0, band_.ph_min - lo_);
    if (start_ph_ < band_.ph_min) return above;
    if (start_ph_ > band_.ph_max) return below;
    return std::max(above, below);
  }
  [[nodiscard]] bool tds_reachable() const { return tds_reachable_; }

 private:
  core::Band band_;
  double start_ph_;
  bool tds_reachable_ = true;
  double lo_, hi_;
};

// Pump ms per litre of a dosing bottle, for minimums in pump ms.
double ms_per_l(const reservoir::Reservoir& r) { return 3.6e6 / r.params().dosing_pump_l_per_h; }

// The exact dose from the start to the band centre (only for what is out of
// band), in pump ms, and the cycles it needs at the per-dose caps.
void minimum(RunResult& res, const reservoir::Reservoir& r, const core::ControllerConfig& cfg) {
  const auto& b = cfg.control.band;
  const bool ph_out = !ph_in_band(b, r.ph());
  const bool tds_low = r.tds_ppm() < b.tds_min_ppm;
  const auto dose = r.dose_to(ph_out ? (b.ph_min + b.ph_max) / 2 : r.ph(),
                              tds_low ? (b.tds_min_ppm + b.tds_max_ppm) / 2 : 0.0);
  res.min_ph_ms = ph_out ? (dose.ph_up_l + dose.ph_down_l) * ms_per_l(r) : 0.0;
  res.min_ab_ms = dose.ab_mix_l * ms_per_l(r);
  const auto& pumps = cfg.dosing.pumps;
  const int ph_cap = pumps[core::index(dose.ph_up_l > 0 ? core::Pump::ph_up : core::Pump::ph_down)].max_dose_ms;
  const int ab_cap = pumps[core::index(core::Pump::ab_mix)].max_dose_ms;
  auto cycles = [](double ms, int cap) { return static_cast<int>(std::ceil(ms / cap - 1e-9)); };
  res.oracle_cycles = std::max(cycles(res.min_ph_ms, ph_cap), cycles(res.min_ab_ms, ab_cap));
}

// A grow judged on the bulk at every reading (GrowResult).
class GrowJudge {
 public:
  GrowJudge(const core::ControllerConfig& cfg, const GrowSpec& spec, double sample_s)
      : band_(cfg.control.band), high_l_(cfg.level.high_l), alkalinity_meq_per_l_(spec.supply_alkalinity_meq_per_l.value_or(0.0)),
        sample_s_(sample_s) {
    for (std::size_t i = 0; i < spec.params.bottle_ml.size(); ++i)
      if (spec.params.bottle_ml[i]) finite_.push_back(static_cast<core::Pump>(i));  // the channels' order
  }
  // A dose of `pump` was sent: one more on a dry bottle, if it is dry.
  void dosed(core::Pump pump) {
    if (dry_since_[core::index(pump)]) ++dry_doses_[core::index(pump)];
  }
  // The exact dose from a fill to the band centre (pH only, where out of band).
  void fill(const reservoir::Reservoir& r) {
    if (ph_in_band(band_, r.ph())) return;
    recovering_ = true;  // a fresh fill starts out of band: that is not an excursion
    const auto dose = r.dose_to((band_.ph_min + band_.ph_max) / 2, 0.0);
    res_.min_ph_up_ms += dose.ph_up_l * ms_per_l(r);
    res_.min_ph_down_ms += dose.ph_down_l * ms_per_l(r);
  }
  void sample(double t_s, const reservoir::Reservoir& r) {
    const double ph = r.ph(), tds = r.tds_ppm();
    res_.judged_s += sample_s_;
    if (ph_in_band(band_, ph)) res_.ph_in_band_s += sample_s_;
    const double centre = (band_.ph_min + band_.ph_max) / 2;
    res_.ph_sq_dev_s += (ph - centre) * (ph - centre) * sample_s_;
    if (recovering_ && ph_in_band(band_, ph)) recovering_ = false;
    if (!recovering_)
      res_.worst_excursion_ph = std::max({res_.worst_excursion_ph, ph - band_.ph_max, band_.ph_min - ph});
    if (tds <= band_.tds_max_ppm) {
      res_.tds_judged_s += sample_s_;
      if (tds >= band_.tds_min_ppm) res_.tds_in_band_s += sample_s_;
    }
    for (const auto pump : finite_) {
      auto& since = dry_since_[core::index(pump)];
      if (!r.bottle_dry(core::channel(pump))) {
        since.reset();
      } else if (!since) {
        since = t_s;
        alarmed_[core::index(pump)] = false;
        dry_doses_[core::index(pump)] = 0;
      }
    }
    if (res_.trace.empty() || t_s >= res_.trace.back().t_s + kTraceS) res_.trace.push_back({t_s, ph, tds});
  }
  // The pump whose bottle is dry, when this is its alarm (the first since it ran dry).
  std::optional<core::Pump> alarm(double t_s, const std::string& code, const reservoir::Reservoir& r) {
    // A policy that overdoses fills the tank: the level alarm is then true.
    if (code == "level_high" && r.volume_l() > high_l_ - 0.5) {
      ++res_.level_high_alarms;
      return std::nullopt;
    }
    // A dry bottle shows as bottle_empty_<pump> (two doses the learned
    // response was sure of moved nothing) or no_effect_<pump> (three doses):
    // the first is its alarm, a second one for the same dry spell is no false one.
    for (const auto pump : finite_) {
      const auto i = core::index(pump);
      const std::string name = core::to_string(pump);
      if (!dry_since_[i] || (code != "bottle_empty_" + name && code != "no_effect_" + name)) continue;
      if (alarmed_[i]) return std::nullopt;
      alarmed_[i] = true;
      res_.bottle_alarm_latency_s.push_back(t_s - *dry_since_[i]);
      return pump;
    }
    ++res_.false_alarms;
    res_.false_alarm_codes.push_back(code);
    return std::nullopt;
  }
  GrowResult finish(const reservoir::Reservoir& r, const RunResult& run) {
    res_.days = r.time_s() / reservoir::kSecondsPerDay;
    for (std::size_t i = 0; i < dry_since_.size(); ++i)
      // Missed only if the controller had its kDryDoses doses on the dry
      // bottle to tell (a bottle that ran dry near the end may have had none).
      if (dry_since_[i] && !alarmed_[i] && dry_doses_[i] > kDryDosesToTell)
        res_.bottle_alarm_latency_s.push_back(std::numeric_limits<double>::infinity());
    for (const auto& d : run.doses) (d.pump == core::Pump::ph_up ? res_.ph_up_ms : res_.ph_down_ms) +=
        d.pump == core::Pump::ab_mix ? 0 : d.pulse_ms;
    // What the crop and the supply water added, neutralised by the bottle
    // of the other sign (the bottles' own small W term is negligible here).
    const double base_mol = r.crop_base_mol() + alkalinity_meq_per_l_ * 1e-3 * r.delivered_l(core::channel(core::Pump::water));
    const auto& p = r.params();
    if (base_mol > 0) res_.min_ph_down_ms += base_mol / -p.ph_down.strong_base_mol_per_l * ms_per_l(r);
    if (base_mol < 0) res_.min_ph_up_ms += -base_mol / p.ph_up.strong_base_mol_per_l * ms_per_l(r);
    return res_;
  }

 private:
  static constexpr double kTraceS = 600.0;
  core::Band band_;
  double high_l_;
  bool recovering_ = false;
  double alkalinity_meq_per_l_;
  double sample_s_;
  std::vector<core::Pump> finite_;
  std::array<std::optional<double>, core::kPumpCount> dry_since_{};  // dry now, since then
  std::array<bool, core::kPumpCount> alarmed_{};                     // its alarm came since
  std::array<int, core::kPumpCount> dry_doses_{};                    // doses sent to it since
  static constexpr int kDryDosesToTell = 2;  // bottle_empty's two dry doses (core's kDryDoses)

  GrowResult res_;
};

struct Pulse {
  core::Pump pump;
  int pulse_ms;
  std::int64_t end_ms;
};

class Run {
 public:
  Run(const app::HydrodConfig& config, const core::FisFunction& dose, const RunSpec& spec,
      core::PersistentState state = {})
      : cfg_(config),
        plant_(plant_options(spec)),
        judge_(cfg_.controller.control.band, plant_.reservoir().ph(), plant_.reservoir().tds_ppm()),
        controller_(cfg_.controller, dose, std::move(state)) {
    minimum(res_, plant_.reservoir(), cfg_.controller);
    res_.tds_reachable = judge_.tds_reachable();
    if (spec.plant.grow) {
      grow_spec_ = *spec.plant.grow;
      grow_.emplace(cfg_.controller, *grow_spec_, cfg_.app.sampling.interval_s);
      grow_->fill(plant_.reservoir());
    }
  }

  RunResult go(const RunOptions& o) {
    trace_ = o.trace;
    const std::int64_t end_ms = std::llround(o.duration_s * 1000.0);
    const std::int64_t sample_ms = std::max<std::int64_t>(1, std::llround(cfg_.app.sampling.interval_s * 1000.0));
    const std::int64_t tick_ms = o.tick_ms > 0 ? o.tick_ms : sample_ms;
    std::int64_t next_tick = tick_ms, next_sample = sample_ms;
    set_time(0);
    handle(controller_.on_start(now_));
    handle(controller_.on_link(now_, true));
    while (true) {
      std::int64_t t = std::min(next_tick, next_sample);
      if (pulse_) t = std::min(t, pulse_->end_ms);
      if (t > end_ms) break;
      set_time(t);
      if (pulse_ && pulse_->end_ms == t) {
        const Pulse p = *pulse_;
        relays_off();
        handle(controller_.on_pulse_done(now_, p.pump, p.pulse_ms));
      }
      const bool sampled = t == next_sample;
      if (sampled && grow_) grow_sample();
      if (sampled) {
        handle(controller_.on_sample(now_, read(plant_, t_s(), cfg_.app.sampling.read_samples)));
        next_sample += sample_ms;
      }
      if (t == next_tick) {
        // on_sample has just advanced the cycle at this very instant and no
        // reading can be stale: a tick now would change nothing.
        if (!sampled) handle(controller_.on_tick(now_));
        next_tick += tick_ms;
      }
    }
    set_time(end_ms);
    plant_.advance(t_s());
    const auto& r = plant_.reservoir();
    judge_.saw(r.ph());
    res_.in_band_end = judge_.in_band(r);
    res_.end_ph = r.ph();
    res_.end_tds_ppm = r.tds_ppm();
    res_.overshoot_ph = judge_.overshoot();
    if (grow_) res_.grow = grow_->finish(r, res_);
    return res_;
  }
  [[nodiscard]] const core::ResponseState& learned() const { return controller_.persistent().response; }

 private:
  static sim::PlantOptions plant_options(const RunSpec& spec) {
    sim::PlantOptions o;
    o.reservoir.mix_tau_s = spec.plant.mix_tau_s;
    o.strengths = spec.plant.strengths;
    o.sensors.adc_noise_mv = spec.plant.noise_mv;
    o.sensors.echo_noise_us = spec.plant.noise_echo_us;
    o.sensors.ph_offset = spec.plant.ph_offset;
    o.ph = spec.start.ph;
    o.tds_ppm = spec.start.tds_ppm;
    o.volume_l = spec.plant.volume_l;
    o.seed = spec.seed;
    if (const auto& g = spec.plant.grow) {
      o.reservoir.grow = g->params;
      o.reservoir.uptake_l_per_h = 0.0;  // the crop drinks instead
      o.reservoir.fresh_water.alkalinity_meq_per_l = g->supply_alkalinity_meq_per_l;
      o.temperature_c = g->temperature_c;
    }
    return o;
  }
  // Before the reading at this instant: the refill, if due, then the judge.
  void grow_sample() {
    if (const auto& refill = grow_spec_->refill; refill && !refilled_ && t_s() >= refill->day * reservoir::kSecondsPerDay) {
      refilled_ = true;
      const auto reply = plant_.control({{"cmd", "refill_tank"},
                                         {"ph", refill->fill.ph},
                                         {"tds_ppm", refill->fill.tds_ppm},
                                         {"volume_l", plant_.reservoir().volume_l()}},
                                        t_s());
      if (!reply.value("ok", false)) throw std::logic_error("refill_tank: " + reply.dump());
      grow_->fill(plant_.reservoir());
      handle(controller_.reset_response(now_, std::nullopt, "the tank was refilled", true).actions);
    }
    if (grower_fix_ && t_s() >= grower_fix_->due_s) {
      // The grower answers the alarm: a full bottle, and the lockout released.
      const auto reply =
          plant_.control({{"cmd", "refill_bottle"}, {"bottle", core::to_string(grower_fix_->pump)}}, t_s());
      if (!reply.value("ok", false)) throw std::logic_error("refill_bottle: " + reply.dump());
      // Every alarm that locks the pump out (no_effect_ and bottle_empty_
      // may both have come in one dry spell), as `hydroctl alarms ack` does.
      std::vector<std::int64_t> ids{grower_fix_->alarm_id};
      for (const auto& al : controller_.persistent().alarms)
        if (al.lockout == grower_fix_->pump && al.id != grower_fix_->alarm_id) ids.push_back(al.id);
      for (const auto id : ids) handle(controller_.ack_alarm(now_, id).actions);
      grower_fix_.reset();
    }
    grow_->sample(t_s(), plant_.reservoir());
  }
  [[nodiscard]] double t_s() const { return static_cast<double>(now_.mono_ms) / 1000.0; }
  void set_time(std::int64_t t_ms) {
    now_.mono_ms = t_ms;
    now_.wall_ms = kStartWallMs + t_ms;
  }
  void relays_off() {
    plant_.relays_changed(t_s(), {});
    pulse_.reset();
    judge_.saw(plant_.reservoir().ph());
  }
  void handle(const core::Actions& actions) {
    for (const auto& a : actions) {
      if (const auto* p = std::get_if<core::SendPulse>(&a)) on_pulse(*p);
      if (std::holds_alternative<core::SendStop>(a) && pulse_) relays_off();
      if (const auto* e = std::get_if<core::CycleEvent>(&a)) on_cycle(*e);
      if (const auto* r = std::get_if<core::AlarmRaised>(&a)) {
        res_.alarms.push_back(r->code + ": " + r->message);
        if (grow_)
          if (const auto pump = grow_->alarm(t_s(), r->code, plant_.reservoir()))
            grower_fix_ = GrowerFix{t_s() + kGrowerResponseS, r->alarm_id, *pump};
      }
    }
  }
  void on_pulse(const core::SendPulse& p) {
    std::array<bool, 4> on{};
    on[core::index(p.pump)] = true;
    plant_.relays_changed(t_s(), on);
    pulse_ = Pulse{p.pump, p.pulse_ms, now_.mono_ms + p.pulse_ms};
    if (p.pump != core::Pump::water) {
      res_.doses.push_back({t_s(), p.pump, p.pulse_ms, plant_.reservoir().ph()});
      if (grow_) grow_->dosed(p.pump);
      (p.pump == core::Pump::ab_mix ? res_.ab_ms : res_.ph_ms) += p.pulse_ms;
      if (p.pump != core::Pump::ab_mix) {
        if (last_ph_pump_ && *last_ph_pump_ != p.pump) ++res_.reversals;
        last_ph_pump_ = p.pump;
      }
    }
    handle(controller_.on_pulse_accepted(now_, p.dose_id));
  }
  void on_cycle(const core::CycleEvent& e) {
    if (trace_)
      res_.events.push_back(std::to_string(std::llround(t_s())) + " s " + core::to_string(e.from) + " -> " +
                            core::to_string(e.to) + ": " + e.detail);
    // A decision: judge the bulk before the doses it starts.
    if (e.from == core::CycleState::measuring && !res_.cycles_to_band) {
      plant_.advance(t_s());
      if (judge_.in_band(plant_.reservoir())) res_.cycles_to_band = res_.cycles;
    }
    if (e.to == core::CycleState::dosing) ++res_.cycles;
  }

  const app::HydrodConfig& cfg_;
  sim::Plant plant_;
  Judge judge_;
  core::Controller controller_;
  core::Now now_{};
  std::optional<Pulse> pulse_;
  std::optional<core::Pump> last_ph_pump_;
  RunResult res_;
  bool trace_ = false;
  std::optional<GrowSpec> grow_spec_;
  std::optional<GrowJudge> grow_;
  bool refilled_ = false;
  // A grower refills a bottle and releases its lockout this long after its alarm.
  static constexpr double kGrowerResponseS = 3600.0;
  struct GrowerFix {
    double due_s;
    std::int64_t alarm_id;
    core::Pump pump;
  };
  std::optional<GrowerFix> grower_fix_;
};

}  // namespace

RunResult run_closed_loop(const app::HydrodConfig& config, const core::FisFunction& dose, const RunSpec& run,
                          const RunOptions& options) {
  if (!run.previous_tank) return Run(config, dose, run).go(options);
  // The rack's previous tank, then the refill: only what the controller
  // learned there is carried over (today's totals, alarms and the rest of
  // the state start afresh: a refill is not a restart in the same hour).
  RunSpec before = run;
  before.start = *run.previous_tank;
  before.previous_tank.reset();
  Run first(config, dose, before);
  (void)first.go(options);
  core::PersistentState state;
  state.response = first.learned();
  core::forget_tank(state.response);
  return Run(config, dose, run, std::move(state)).go(options);
}

}  // namespace hydro::bench
