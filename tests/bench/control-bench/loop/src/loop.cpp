// One run on a virtual clock: the Controller's actions go to the plant the
// way hydrod and the firmware carry them out (PULSE accepted at once, DONE at
// the exact end, STOP switches everything off, READ = per-input median of n
// conversions plus the median of the sonar pings), the events come back at
// hydrod's timing (a READ every sampling.interval_s, a tick every 100 ms).
#include "hydro/bench/loop.hpp"

#include <algorithm>
#include <array>
#include <cmath>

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

// The exact dose from the start to the band centre (only for what is out of
// band), in pump ms, and the cycles it needs at the per-dose caps.
void minimum(RunResult& res, const reservoir::Reservoir& r, const core::ControllerConfig& cfg) {
  const auto& b = cfg.control.band;
  const bool ph_out = !ph_in_band(b, r.ph());
  const bool tds_low = r.tds_ppm() < b.tds_min_ppm;
  const auto dose = r.dose_to(ph_out ? (b.ph_min + b.ph_max) / 2 : r.ph(),
                              tds_low ? (b.tds_min_ppm + b.tds_max_ppm) / 2 : 0.0);
  const double ms_per_l = 3.6e6 / r.params().dosing_pump_l_per_h;
  res.min_ph_ms = ph_out ? (dose.ph_up_l + dose.ph_down_l) * ms_per_l : 0.0;
  res.min_ab_ms = dose.ab_mix_l * ms_per_l;
  const auto& pumps = cfg.dosing.pumps;
  const int ph_cap = pumps[core::index(dose.ph_up_l > 0 ? core::Pump::ph_up : core::Pump::ph_down)].max_dose_ms;
  const int ab_cap = pumps[core::index(core::Pump::ab_mix)].max_dose_ms;
  auto cycles = [](double ms, int cap) { return static_cast<int>(std::ceil(ms / cap - 1e-9)); };
  res.oracle_cycles = std::max(cycles(res.min_ph_ms, ph_cap), cycles(res.min_ab_ms, ab_cap));
}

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
    return o;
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
      if (const auto* r = std::get_if<core::AlarmRaised>(&a)) res_.alarms.push_back(r->code + ": " + r->message);
    }
  }
  void on_pulse(const core::SendPulse& p) {
    std::array<bool, 4> on{};
    on[core::index(p.pump)] = true;
    plant_.relays_changed(t_s(), on);
    pulse_ = Pulse{p.pump, p.pulse_ms, now_.mono_ms + p.pulse_ms};
    if (p.pump != core::Pump::water) {
      res_.doses.push_back({t_s(), p.pump, p.pulse_ms, plant_.reservoir().ph()});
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
