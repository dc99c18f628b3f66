#include "hydro/core/sensors.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <sstream>

namespace hydro::core {

namespace {

// Enough history for the longest settle window the config accepts.
constexpr std::size_t kHistory = 30;  // 2 x the largest settle_samples: drift()

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2.0;
}

std::string fmt(double v) {
  std::ostringstream ss;
  ss.precision(4);
  ss << v;
  return ss.str();
}

double line(double x, const PhCalPoint& a, const PhCalPoint& b) {
  return a.ph + (x - a.volts) * (b.ph - a.ph) / (b.volts - a.volts);
}

}  // namespace

double adc_to_volts(int adc_counts, double vref_v) {
  return static_cast<double>(adc_counts) * vref_v / 1024.0;
}

double ph_from_volts(const PhConversion& conv, double volts) {
  const auto& p = conv.points;
  if (p.size() == 2) return line(volts, p[0], p[1]);
  if (p.size() == 3) return volts <= p[1].volts ? line(volts, p[0], p[1]) : line(volts, p[1], p[2]);
  return conv.slope_ph_per_v * volts + conv.offset_ph;
}

double tds_ppm_from_volts(double volts, double temperature_c, double k_factor) {
  const double v = volts / (1.0 + 0.02 * (temperature_c - 25.0));
  return (133.42 * v * v * v - 255.86 * v * v + 857.39 * v) * 0.5 * k_factor;
}

double temperature_c_from_volts(TemperatureSensor sensor, double volts) {
  switch (sensor) {
    case TemperatureSensor::lm35: return volts * 100.0;
    case TemperatureSensor::tmp36: return (volts - 0.5) * 100.0;
    case TemperatureSensor::fixed: break;
  }
  return 0.0;
}

double distance_cm_from_echo(int echo_us, SoundSpeed mode, double us_per_cm,
                             double temperature_c) {
  const double us = static_cast<double>(echo_us);
  if (mode == SoundSpeed::fixed) return us / us_per_cm;
  const double speed_m_per_s = 331.3 + 0.606 * temperature_c;
  return us * 1e-6 * speed_m_per_s * 100.0 / 2.0;
}

double volume_l_from_distance(const Reservoir& r, double distance_cm) {
  if (r.shape == ReservoirShape::table) {
    const auto& t = r.table;
    if (t.empty()) return 0.0;
    if (distance_cm <= t.front().distance_cm) return t.front().volume_l;
    if (distance_cm >= t.back().distance_cm) return t.back().volume_l;
    for (std::size_t i = 1; i < t.size(); ++i) {
      if (distance_cm <= t[i].distance_cm) {
        const auto& a = t[i - 1];
        const auto& b = t[i];
        return a.volume_l + (distance_cm - a.distance_cm) * (b.volume_l - a.volume_l) /
                                (b.distance_cm - a.distance_cm);
      }
    }
    return t.back().volume_l;
  }
  const double height_cm = std::max(0.0, r.sensor_height_cm - distance_cm);
  const double area_cm2 = r.shape == ReservoirShape::cylindrical
                              ? std::numbers::pi * r.diameter_cm * r.diameter_cm / 4.0
                              : r.length_cm * r.width_cm;
  return area_cm2 * height_cm / 1000.0;
}

const char* to_string(SensorFault f) {
  switch (f) {
    case SensorFault::none: return "none";
    case SensorFault::na: return "na";
    case SensorFault::range: return "range";
    case SensorFault::spike: return "spike";
    case SensorFault::stuck: return "stuck";
    case SensorFault::stale: return "stale";
  }
  return "?";
}

const char* to_string(Sensor s) {
  switch (s) {
    case Sensor::ph: return "ph";
    case Sensor::tds: return "tds";
    case Sensor::temperature: return "temperature";
    case Sensor::volume: return "volume";
  }
  return "?";
}

SensorChannel::SensorChannel(Plausibility limits, FilterConfig filter, std::string unit)
    : limits_(limits), filter_(filter), unit_(std::move(unit)) {}

void SensorChannel::reset() {
  good_.clear();
  median_.reset();
  last_sample_ms_.reset();
  consecutive_bad_ = 0;
  consecutive_good_ = 0;
  fault_ = SensorFault::none;
  detail_.clear();
  step_.reset();
}

void SensorChannel::relearn() {
  const auto last = last_sample_ms_;
  reset();
  last_sample_ms_ = last;
}

void SensorChannel::expect_step(MonoMs now, const ExpectedStep& step) {
  // Nothing to compare with yet: the spike rule is not armed either.
  if (good_.empty() || !(step.max_step > 0) || step.until_ms <= now) return;
  if (!step_ || step_->until_ms < now) step_ = StepWindow{window_median(), 0, 0, step.until_ms};
  (step.direction == StepDirection::up ? step_->up : step_->down) += step.max_step;
  step_->until_ms = std::max(step_->until_ms, step.until_ms);
}

bool SensorChannel::expected_step(MonoMs now, double v, double med) const {
  if (!step_ || now > step_->until_ms) return false;
  // Beyond what the dose could do, by more than the probe's own spike
  // allowance, is still a spike; so is any jump against the dose.
  if (v > med) return step_->up > 0 && v <= step_->from + step_->up + limits_.spike;
  return step_->down > 0 && v >= step_->from - step_->down - limits_.spike;
}

void SensorChannel::set_fault(SensorFault kind, std::string detail) {
  fault_ = kind;
  detail_ = std::move(detail);
}

void SensorChannel::bad(SensorFault kind, std::string detail) {
  consecutive_good_ = 0;
  if (++consecutive_bad_ < filter_.fault_after) return;
  set_fault(kind, std::move(detail));
  // A spike fault means the median no longer describes the water (or the
  // probe jumped for good): relearn from scratch before trusting it again.
  if (kind == SensorFault::spike) {
    good_.clear();
    median_.reset();
  }
}

void SensorChannel::add(MonoMs now, std::optional<double> value) {
  last_sample_ms_ = now;
  if (!value) return bad(SensorFault::na, "no valid reading (probe disconnected or at a rail)");
  const double v = *value;
  if (!std::isfinite(v) || v < limits_.min || v > limits_.max)
    return bad(SensorFault::range,
               "reading " + fmt(v) + " " + unit_ + " outside [" + fmt(limits_.min) + ", " +
                   fmt(limits_.max) + "]");
  if (good_.size() >= 3) {
    const double med = window_median();
    if (std::fabs(v - med) > limits_.spike && !expected_step(now, v, med))
      return bad(SensorFault::spike,
                 "reading jumped to " + fmt(v) + " " + unit_ + " from a median of " + fmt(med));
  }
  consecutive_bad_ = 0;
  ++consecutive_good_;
  if (good_.empty() || std::fabs(v - stuck_ref_) > limits_.stuck_band) {
    stuck_ref_ = v;
    stuck_since_ = now;
  }
  good_.push_back({now, v});
  while (good_.size() > std::max<std::size_t>(kHistory, static_cast<std::size_t>(filter_.window)))
    good_.pop_front();
  median_.reset();
  const bool stuck = limits_.stuck_s > 0 &&
                     static_cast<double>(now - stuck_since_) >= limits_.stuck_s * 1000.0;
  if (stuck)
    set_fault(SensorFault::stuck, "reading stuck at " + fmt(stuck_ref_) + " " + unit_ + " for " +
                                      fmt(static_cast<double>(now - stuck_since_) / 1000.0) + " s");
  else if (fault_ != SensorFault::none && consecutive_good_ >= filter_.clear_after)
    set_fault(SensorFault::none, {});
}

void SensorChannel::check_stale(MonoMs now, MonoMs since, MonoMs stale_ms) {
  const MonoMs last = std::max(last_sample_ms_.value_or(since), since);
  if (now - last < stale_ms || fault_ == SensorFault::stale) return;
  good_.clear();
  median_.reset();
  consecutive_good_ = 0;
  set_fault(SensorFault::stale, "no reading for " + fmt(static_cast<double>(now - last) / 1000.0) + " s");
}

double SensorChannel::window_median() const {
  // Asked for many times per sample (status, alarms, the level watch): kept
  // until the window changes.
  if (!median_) median_ = compute_median();
  return *median_;
}

double SensorChannel::compute_median() const {
  const std::size_t n = std::min<std::size_t>(good_.size(), static_cast<std::size_t>(filter_.window));
  // This runs for every sample and every tick: no allocation for the windows
  // the config accepts (1..15).
  std::array<double, 15> w{};
  if (n > w.size()) {
    std::vector<double> v;
    for (std::size_t i = good_.size() - n; i < good_.size(); ++i) v.push_back(good_[i].value);
    return median(std::move(v));
  }
  for (std::size_t i = 0; i < n; ++i) w[i] = good_[good_.size() - n + i].value;
  std::sort(w.begin(), w.begin() + static_cast<std::ptrdiff_t>(n));
  return n % 2 == 1 ? w[n / 2] : (w[n / 2 - 1] + w[n / 2]) / 2.0;
}

std::optional<double> SensorChannel::value() const {
  if (!healthy() || good_.empty()) return std::nullopt;
  return window_median();
}

std::optional<double> SensorChannel::drift(MonoMs since, int n) const {
  const auto count = static_cast<std::size_t>(n);
  if (!healthy() || n <= 0 || good_.size() < 2 * count) return std::nullopt;
  std::vector<double> older, newer;
  for (std::size_t i = good_.size() - 2 * count; i < good_.size(); ++i) {
    if (good_[i].at < since) return std::nullopt;
    (i < good_.size() - count ? older : newer).push_back(good_[i].value);
  }
  return median(std::move(newer)) - median(std::move(older));
}

std::optional<double> SensorChannel::settled(MonoMs since, int n, double spread) const {
  const auto count = static_cast<std::size_t>(n);
  if (!healthy() || n <= 0 || good_.size() < count) return std::nullopt;
  std::vector<double> w;
  for (std::size_t i = good_.size() - count; i < good_.size(); ++i) {
    if (good_[i].at < since) return std::nullopt;
    w.push_back(good_[i].value);
  }
  const auto [lo, hi] = std::minmax_element(w.begin(), w.end());
  if (*hi - *lo > spread) return std::nullopt;
  return median(std::move(w));
}

}  // namespace hydro::core
