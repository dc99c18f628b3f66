#pragma once
// Test rig for the controller: a virtual clock, a tiny plant that responds to
// pulses, and invariants checked on every action: one pulse at a time, never
// a pulse while the link is down, never a pulse above its cap or the
// firmware's maximum.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <iostream>
#include <numbers>

#include "hydro/core/controller.hpp"

namespace hydro::core::testing {

inline constexpr std::int64_t kStartWall = 1714543200000;  // 2024-05-01T06:00:00Z
inline constexpr std::int64_t kDayMs = 86400000;

// Shaped like the paper's FIS surface (Figs. 7-8): deterministic and smooth.
inline FisOutput paper_like_fis(double ph, double tds) {
  FisOutput o;
  // Like the paper's "fast" output sets, even a small error gives a real dose.
  if (ph < 5.5) o = {std::min(2000.0, 300 + (5.5 - ph) * 700), 0, 0, true, false, false};
  if (ph > 6.5) o = {0, std::min(2000.0, 300 + (ph - 6.5) * 450), 0, false, true, false};
  if (tds < 1050) {
    o.ab_mix_ms = std::min(4500.0, 400 + (1050 - tds) * 5.0);
    o.ab_mix_fired = true;
  }
  return o;
}

// A reservoir: every pump changes it while it runs; the probes see the change
// through a first-order mixing lag.
struct Plant {
  double ph = 6.0, tds_ppm = 1200, volume_l = 20, temperature_c = 25;
  double mix_tau_s = 10;
  std::optional<double> probe_ph, probe_tds;  // what the probes see
  std::optional<double> ph_glitch;            // one wild reading
  std::optional<double> ph_spikes;            // every third reading from the 4th on
  double ph_per_up_ms = 0.0015, ph_per_down_ms = 0.0015;
  double ppm_per_ab_ms = 0.22, ph_per_ab_ms = 0.00004;
  double water_l_per_ms = 0.0001;  // 100 mL/s
  bool ph_probe_na = false, tds_probe_na = false, sonar_na = false;
  int sonar_noise_us = 0;  // alternating echo error on top of the one count
  std::array<bool, kPumpCount> empty{};  // bottle or water supply empty
  int tick = 0;

  void run(Pump p, int ms) {
    if (empty[index(p)]) return;
    const double t = ms;
    switch (p) {
      case Pump::ph_up: ph += t * ph_per_up_ms; break;
      case Pump::ph_down: ph -= t * ph_per_down_ms; break;
      case Pump::ab_mix:
        tds_ppm += t * ppm_per_ab_ms;
        ph -= t * ph_per_ab_ms;
        break;
      case Pump::water: {
        const double added = t * water_l_per_ms;
        tds_ppm *= volume_l / (volume_l + added);
        volume_l += added;
        break;
      }
    }
  }
  static int adc(double volts) { return static_cast<int>(std::lround(volts * 1024.0 / 5.0)); }
  void mix(double dt_s) {
    const double a = std::min(1.0, dt_s / mix_tau_s);
    probe_ph = probe_ph ? *probe_ph + (ph - *probe_ph) * a : ph;
    probe_tds = probe_tds ? *probe_tds + (tds_ppm - *probe_tds) * a : tds_ppm;
  }
  RawSample sample() {
    // One ADC count of alternating noise, like a real probe.
    const int n = (++tick % 2 == 0) ? 1 : -1;
    const bool spike = ph_spikes && tick > 3 && tick % 3 == 1;
    const double seen_ph = ph_glitch ? *ph_glitch : spike ? *ph_spikes : probe_ph.value_or(ph);
    const double seen_tds = probe_tds.value_or(tds_ppm);
    ph_glitch.reset();
    double lo = 0, hi = 3;  // invert the SEN0244 curve at 25 °C
    for (int i = 0; i < 60; ++i) {
      const double mid = (lo + hi) / 2;
      (tds_ppm_from_volts(mid, 25, 1.0) < seen_tds ? lo : hi) = mid;
    }
    const double distance_cm = 40.0 - volume_l * 1000.0 / (std::numbers::pi * 15.0 * 15.0);
    RawSample s;
    if (!ph_probe_na) s.ph_adc = adc(seen_ph / 3.5) + n;
    if (!tds_probe_na) s.tds_adc = adc(lo) + n;
    s.temp_adc = adc(temperature_c / 100.0);
    if (!sonar_na)
      s.echo_us = static_cast<int>(std::lround(distance_cm * 58.0)) + n * (1 + sonar_noise_us);
    return s;
  }
};

// The paper's policy: these scenarios test the cycle and its safety rules on
// the toy plant above. Adaptive dosing is tested on the reservoir model
// (adaptive_test.cpp).
inline ControllerConfig test_config() {
  ControllerConfig c;
  c.control.adaptive = false;
  return c;
}

// pH Up may run 3 s a day, and a pump without effect is never locked out: the
// FIS keeps asking until the daily cap stops it.
inline ControllerConfig small_day_cap() {
  auto cfg = test_config();
  cfg.dosing.pumps[index(Pump::ph_up)].max_day_ms = 3000;
  cfg.dosing.no_effect_doses = 100;
  return cfg;
}

// The plant is any type with run(Pump, ms), mix(dt_s) and sample().
template <class PlantT>
class BasicRig {
 public:
  explicit BasicRig(ControllerConfig cfg = test_config(), PersistentState ps = {},
                    FisFunction fis = paper_like_fis)
      : cfg_(cfg), c(std::move(cfg), std::move(fis), std::move(ps)) {}

  ~BasicRig() {
    if (::testing::Test::HasFailure())
      for (const auto& e : events) std::cerr << to_string(e.from) << " -> " << to_string(e.to) << ": " << e.detail << "\n";
  }
  void start(const std::vector<PendingDose>& pending = {}) {
    handle(c.on_start(now, pending));
    handle(c.on_link(now, true));
  }
  void set_link(bool up) {
    link = up;
    if (!up) running.reset();  // the firmware's failsafe stops the relays
    handle(c.on_link(now, up));
  }
  void handle(const Actions& actions) {
    for (const auto& a : actions) {
      if (const auto* p = std::get_if<SendPulse>(&a)) on_pulse(*p);
      if (std::holds_alternative<SendStop>(a)) {
        ++stops;
        running.reset();
      }
      if (const auto* r = std::get_if<AlarmRaised>(&a)) raised.push_back(*r);
      if (const auto* r = std::get_if<AlarmCleared>(&a)) cleared.push_back(*r);
      if (const auto* e = std::get_if<CycleEvent>(&a)) {
        events.push_back(*e);
        log.push_back(std::string("cycle ") + to_string(e->from) + " -> " + to_string(e->to));
      }
      if (std::holds_alternative<FillStarted>(a)) log.emplace_back("fill_started");
      if (const auto* f = std::get_if<FillFinished>(&a)) {
        fills.push_back(*f);
        log.push_back(std::string("fill_finished ") + to_string(f->outcome));
      }
    }
  }
  void step() {
    now.mono_ms += 100;
    now.wall_ms += 100;
    plant.mix(0.1);
    if (running) {
      const int ms = std::min(100, running->left_ms);
      plant.run(running->pump, ms);
      running->left_ms -= ms;
      if (running->left_ms == 0) {
        const auto r = *running;
        running.reset();
        handle(c.on_pulse_done(now, r.pump, r.pulse_ms));
      }
    }
    if (link && sampling && now.mono_ms % 1000 == 0) handle(c.on_sample(now, plant.sample()));
    handle(c.on_tick(now));
  }
  void run_s(double s) {
    for (int i = 0; i < static_cast<int>(s * 10); ++i) step();
  }
  bool run_until(const std::function<bool()>& done, double max_s) {
    for (int i = 0; i < static_cast<int>(max_s * 10); ++i) {
      if (done()) return true;
      step();
    }
    return done();
  }
  std::vector<SendPulse> pulses_of(Pump p) const {
    std::vector<SendPulse> out;
    for (const auto& s : pulses)
      if (s.pump == p) out.push_back(s);
    return out;
  }
  std::int64_t total_ms(Pump p) const {
    std::int64_t t = 0;
    for (const auto& s : pulses_of(p)) t += s.pulse_ms;
    return t;
  }
  bool alarm_raised(const std::string& code) const {
    return std::any_of(raised.begin(), raised.end(), [&](const auto& a) { return a.code == code; });
  }
  std::optional<std::int64_t> open_alarm(const std::string& code) const {
    for (const auto& a : c.persistent().alarms)
      if (a.code == code) return a.id;
    return std::nullopt;
  }
  // Pulses grouped by the dosing phase that sent them.
  std::vector<std::vector<Pump>> cycles() const { return cycles_; }

  ControllerConfig cfg_;
  Controller c;
  PlantT plant;
  Now now{0, kStartWall, 0};
  bool link = true;
  bool sampling = true;
  int stops = 0;
  std::vector<SendPulse> pulses;
  std::vector<AlarmRaised> raised;
  std::vector<AlarmCleared> cleared;
  std::vector<CycleEvent> events;
  std::vector<FillFinished> fills;
  std::vector<std::string> log;  // cycle transitions and fill actions, in order
  struct Running { Pump pump; int pulse_ms; int left_ms; };
  std::optional<Running> running;

 private:
  void on_pulse(const SendPulse& p) {
    EXPECT_TRUE(link) << "pulse while the link is down: " << p.reason;
    EXPECT_FALSE(running) << "pulse " << to_string(p.pump) << " while another runs";
    EXPECT_GT(p.pulse_ms, 0);
    EXPECT_LE(p.pulse_ms, cfg_.dosing.pumps[index(p.pump)].max_dose_ms);
    EXPECT_LE(p.pulse_ms, firmware_max_ms(p.pump));
    if (!pulses.empty()) {
      EXPECT_GT(p.dose_id, pulses.back().dose_id);
    }
    pulses.push_back(p);
    if (c.state() == CycleState::dosing) {
      if (events.empty() || last_dosing_event_ != events.size()) cycles_.emplace_back();
      cycles_.back().push_back(p.pump);
      last_dosing_event_ = events.size();
    }
    running = Running{p.pump, p.pulse_ms, p.pulse_ms};
    handle(c.on_pulse_accepted(now, p.dose_id));
  }
  std::vector<std::vector<Pump>> cycles_;
  std::size_t last_dosing_event_ = static_cast<std::size_t>(-1);
};
using Rig = BasicRig<Plant>;

inline bool in_band(const Plant& p) {
  return p.ph >= 5.5 && p.ph <= 6.5 && p.tds_ppm >= 1050 && p.tds_ppm <= 1400;
}

template <class R>
void expect_no_up_and_down_in_one_cycle(const R& r) {
  for (const auto& cycle : r.cycles()) {
    const bool up = std::count(cycle.begin(), cycle.end(), Pump::ph_up) > 0;
    const bool down = std::count(cycle.begin(), cycle.end(), Pump::ph_down) > 0;
    EXPECT_FALSE(up && down);
  }
}

}  // namespace hydro::core::testing
