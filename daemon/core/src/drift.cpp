#include "hydro/core/drift.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace hydro::core {

namespace {

constexpr double kDayMs = 86'400'000.0;
constexpr double kOmega = 2.0 * std::numbers::pi;  // one wave a day, t in days

// Solves m x = v for a symmetric positive definite m (Gauss-Jordan; 3x3).
template <typename Mat, typename Vec>
bool invert(Mat m, Mat& inv) {
  constexpr std::size_t n = std::tuple_size_v<Vec>;
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j) inv[i][j] = i == j ? 1.0 : 0.0;
  for (std::size_t c = 0; c < n; ++c) {
    std::size_t p = c;
    for (std::size_t r = c + 1; r < n; ++r)
      if (std::fabs(m[r][c]) > std::fabs(m[p][c])) p = r;
    if (!(std::fabs(m[p][c]) > 1e-300)) return false;
    std::swap(m[p], m[c]);
    std::swap(inv[p], inv[c]);
    const double d = m[c][c];
    for (std::size_t j = 0; j < n; ++j) m[c][j] /= d, inv[c][j] /= d;
    for (std::size_t r = 0; r < n; ++r) {
      if (r == c) continue;
      const double k = m[r][c];
      for (std::size_t j = 0; j < n; ++j) m[r][j] -= k * m[c][j], inv[r][j] -= k * inv[c][j];
    }
  }
  return true;
}

}  // namespace

void DriftEstimator::Sums::scale(double k) {
  w *= k, y *= k, yy *= k;
  for (std::size_t i = 0; i < kN; ++i) {
    f[i] *= k, fy[i] *= k;
    for (std::size_t j = 0; j < kN; ++j) ff[i][j] *= k;
  }
}

DriftEstimator::DriftEstimator(double noise, double memory_days, double prior_mean_sd, double prior_wave_sd)
    : noise_(noise), memory_days_(memory_days), prior_mean_sd_(prior_mean_sd), prior_wave_sd_(prior_wave_sd) {}

void DriftEstimator::reset() { *this = DriftEstimator(noise_, memory_days_, prior_mean_sd_, prior_wave_sd_); }

void DriftEstimator::decay_to(std::int64_t wall_ms) {
  // A clock stepped back forgets nothing and adds no time.
  const double dt_days = std::max(0.0, static_cast<double>(wall_ms - last_ms_) / kDayMs);
  const double k = std::exp(-dt_days / memory_days_);
  for (auto& row : a_closed_)
    for (double& x : row) x *= k;
  for (double& x : b_closed_) x *= k;
  ss_closed_ *= k;
  n_closed_ *= k;
  span_days_ *= k;
  open_.scale(k);
}

void DriftEstimator::add(std::int64_t wall_ms, double value) {
  if (!std::isfinite(value)) return;
  if (!any_) {
    origin_ms_ = wall_ms;
    last_ms_ = wall_ms;
    any_ = true;
  }
  decay_to(wall_ms);
  if (open_started_) span_days_ += std::max(0.0, static_cast<double>(wall_ms - last_ms_) / kDayMs);
  last_ms_ = std::max(last_ms_, wall_ms);
  const double t = static_cast<double>(wall_ms - origin_ms_) / kDayMs;
  const Vec f{t, std::sin(kOmega * t) / kOmega, -std::cos(kOmega * t) / kOmega};
  Sums& s = open_;
  s.w += 1, s.y += value, s.yy += value * value;
  for (std::size_t i = 0; i < kN; ++i) {
    s.f[i] += f[i];
    s.fy[i] += f[i] * value;
    for (std::size_t j = 0; j < kN; ++j) s.ff[i][j] += f[i] * f[j];
  }
  open_started_ = true;
  ++open_count_;
}

DriftEstimator::Centred DriftEstimator::centred(const Sums& s) const {
  Centred c;
  if (!(s.w > 0)) return c;
  for (std::size_t i = 0; i < kN; ++i) {
    c.b[i] = s.fy[i] - s.f[i] * s.y / s.w;
    for (std::size_t j = 0; j < kN; ++j) c.a[i][j] = s.ff[i][j] - s.f[i] * s.f[j] / s.w;
  }
  c.ss = std::max(0.0, s.yy - s.y * s.y / s.w);
  return c;
}

void DriftEstimator::break_stretch() {
  if (!open_started_) return;
  const Centred c = centred(open_);
  // Its own slope (the linear term alone), for consistent().
  if (open_count_ >= kMinStretchReadings && c.a[0][0] > 0) {
    std::rotate(recent_slopes_.begin(), recent_slopes_.begin() + 1, recent_slopes_.end());
    recent_slopes_.back() = c.b[0] / c.a[0][0];
    recent_count_ = std::min(recent_count_ + 1, kConsistentStretches);
  }
  for (std::size_t i = 0; i < kN; ++i) {
    b_closed_[i] += c.b[i];
    for (std::size_t j = 0; j < kN; ++j) a_closed_[i][j] += c.a[i][j];
  }
  ss_closed_ += c.ss;
  n_closed_ += std::max(0.0, open_.w - 1.0);
  open_ = Sums{};
  open_started_ = false;
  open_count_ = 0;
}

DriftEstimator::Fit DriftEstimator::fit() const {
  const Centred o = centred(open_);
  Mat a = a_closed_;
  Vec b = b_closed_;
  for (std::size_t i = 0; i < kN; ++i) {
    b[i] += o.b[i];
    for (std::size_t j = 0; j < kN; ++j) a[i][j] += o.a[i][j];
  }
  const double ss = ss_closed_ + o.ss;
  const double n = n_closed_ + std::max(0.0, open_.w - 1.0);
  // Prior: no drift and no wave assumed, each about its prior's size.
  const Vec prior_var{prior_mean_sd_ * prior_mean_sd_, prior_wave_sd_ * prior_wave_sd_,
                      prior_wave_sd_ * prior_wave_sd_};
  // The residual variance: the probe's noise at least, more where the
  // readings scatter about the fit (a first pass at the noise floor).
  auto solve = [&](double var) {
    Mat m{};
    Vec rhs{};
    for (std::size_t i = 0; i < kN; ++i) {
      rhs[i] = b[i] / var;
      for (std::size_t j = 0; j < kN; ++j) m[i][j] = a[i][j] / var + (i == j ? 1.0 / prior_var[i] : 0.0);
    }
    Fit f;
    f.var = var;
    if (!invert<Mat, Vec>(m, f.cov)) return f;
    for (std::size_t i = 0; i < kN; ++i)
      for (std::size_t j = 0; j < kN; ++j) f.theta[i] += f.cov[i][j] * rhs[j];
    return f;
  };
  Fit f = solve(noise_ * noise_);
  double explained = 0;
  for (std::size_t i = 0; i < kN; ++i) explained += f.theta[i] * b[i];
  const double dof = n - kN;
  if (dof > 1) {
    const double var = std::max(noise_ * noise_, (ss - explained) / dof);
    if (var > noise_ * noise_ * 1.0001) f = solve(var);
  }
  return f;
}

std::optional<double> DriftEstimator::expected(std::int64_t wall_ms) const {
  if (open_count_ < kMinStretchReadings || !(open_.w > 0)) return std::nullopt;
  const Fit fit_now = fit();
  auto features = [&](std::int64_t ms) {
    const double t = static_cast<double>(ms - origin_ms_) / kDayMs;
    return Vec{t, std::sin(kOmega * t) / kOmega, -std::cos(kOmega * t) / kOmega};
  };
  const Vec f = features(wall_ms);
  double level = open_.y / open_.w;
  for (std::size_t i = 0; i < kN; ++i) level += fit_now.theta[i] * (f[i] - open_.f[i] / open_.w);
  return level;
}

double DriftEstimator::scatter() const { return std::sqrt(fit().var); }

bool DriftEstimator::consistent() const {
  const DriftRate m = mean();
  if (!(std::fabs(m.per_day) >= kSigmas * m.sd_per_day) || recent_count_ < kConsistentStretches) return false;
  return std::all_of(recent_slopes_.begin(), recent_slopes_.end(),
                     [&](double s) { return s * m.per_day > 0; });
}

DriftRate DriftEstimator::mean() const {
  const Fit f = fit();
  return {f.theta[0], std::sqrt(std::max(0.0, f.cov[0][0])), span_days_};
}

double DriftEstimator::rate_at(std::int64_t wall_ms) const {
  const Fit f = fit();
  const double t = static_cast<double>(wall_ms - origin_ms_) / kDayMs;
  return f.theta[0] + f.theta[1] * std::cos(kOmega * t) + f.theta[2] * std::sin(kOmega * t);
}

double DriftEstimator::change(std::int64_t from_ms, std::int64_t span_ms) const {
  const Fit f = fit();
  auto level = [&](std::int64_t ms) {
    const double t = static_cast<double>(ms - origin_ms_) / kDayMs;
    return f.theta[0] * t + f.theta[1] * std::sin(kOmega * t) / kOmega -
           f.theta[2] * std::cos(kOmega * t) / kOmega;
  };
  return level(from_ms + span_ms) - level(from_ms);
}

}  // namespace hydro::core
