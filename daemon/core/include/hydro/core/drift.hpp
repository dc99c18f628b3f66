#pragma once
// How the reservoir drifts between doses (docs/control.md, "Drift"): the
// rate of a reading (pH, or ppm for TDS) per day, with its day/night shape,
// fitted to the settled readings of the decisions in between. Pure: the
// controller hands in readings with their wall clock.
//
// Between two doses (or fills) the reading follows
//     y(t) = L + a t + (b/w) sin(w t) - (c/w) cos(w t),   w = 2 pi / day
// so its rate is a + b cos(w t) + c sin(w t): a mean drift (the crop's
// base or acid flux, CO2 exchange) and a daily wave (light, temperature).
// The level L is unknown per stretch (each dose or fill moves it), so each
// stretch contributes its readings' centred sums; the rest is weighted
// least squares with exponential forgetting (`memory_days`), so a drift
// that grows with the crop is followed, and a small prior on a, b and c
// keeps a day of data from inventing a wave.
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>

namespace hydro::core {

struct DriftRate {
  double per_day = 0;     // the mean drift a
  double sd_per_day = 0;  // its standard error
  double data_days = 0;   // the time span the fit rests on (forgetting included)
};

class DriftEstimator {
 public:
  // noise: one settled reading's standard deviation; the fit's own
  // residuals raise it where the reservoir is noisier than that.
  // prior_mean_sd, prior_wave_sd: the mean drift and the daily wave's
  // size thought likely before any data (per day). The mean's is wide: the
  // readings soon tell it; the wave's keeps a day of data from inventing one.
  DriftEstimator(double noise, double memory_days, double prior_mean_sd, double prior_wave_sd);

  // A settled reading at wall clock `wall_ms`.
  void add(std::int64_t wall_ms, double value);
  // A dose, a fill, a calibration or a refill moved the level: the next
  // reading starts a new stretch.
  void break_stretch();
  // Forget everything (a new tank whose drift is its own).
  void reset();

  [[nodiscard]] DriftRate mean() const;
  // The change expected from `from_ms` over `span_ms` (the rate, with its
  // daily wave, integrated).
  [[nodiscard]] double change(std::int64_t from_ms, std::int64_t span_ms) const;
  // The rate (wave included) at `wall_ms`, per day.
  [[nodiscard]] double rate_at(std::int64_t wall_ms) const;
  // The reading the fit expects at `wall_ms` in the present stretch, once
  // it holds kMinStretchReadings; and how far readings scatter about it.
  // A reading far from it is a spike, or a step no pulse explains.
  [[nodiscard]] std::optional<double> expected(std::int64_t wall_ms) const;
  [[nodiscard]] double scatter() const;
  static constexpr int kMinStretchReadings = 3;
  // The mean drift stands out of the noise (kSigmas standard errors) and
  // the last kConsistentStretches stretches of kMinStretchReadings each
  // drifted its way on their own: one step that no pulse explains (a probe
  // slid into other water) is no drift to correct doses for.
  [[nodiscard]] bool consistent() const;
  static constexpr int kConsistentStretches = 3;
  static constexpr double kSigmas = 3.0;

 private:
  static constexpr std::size_t kN = 3;
  using Vec = std::array<double, kN>;
  using Mat = std::array<Vec, kN>;
  struct Sums {
    double w = 0, y = 0, yy = 0;
    Vec f{}, fy{};
    Mat ff{};
    void scale(double k);
  };
  // A stretch's contribution with its level eliminated.
  struct Centred {
    Mat a{};
    Vec b{};
    double ss = 0;  // sum of squares about its mean
  };
  [[nodiscard]] Centred centred(const Sums& s) const;
  // The solution (a, b, c), its covariance and the residual variance.
  struct Fit {
    Vec theta{};
    Mat cov{};
    double var = 0;  // the residual variance it was solved with
  };
  [[nodiscard]] Fit fit() const;
  void decay_to(std::int64_t wall_ms);

  double noise_;
  double memory_days_;
  double prior_mean_sd_, prior_wave_sd_;
  std::int64_t origin_ms_ = 0;   // t = 0 of the linear feature (first reading)
  std::int64_t last_ms_ = 0;
  bool any_ = false;
  Mat a_closed_{};
  Vec b_closed_{};
  double ss_closed_ = 0;
  double n_closed_ = 0;  // decayed readings in closed stretches, less one per stretch
  double span_days_ = 0;  // decayed time the fit has seen
  Sums open_;
  bool open_started_ = false;
  int open_count_ = 0;  // readings in the present stretch
  std::array<double, kConsistentStretches> recent_slopes_{};  // per day, newest last
  int recent_count_ = 0;
};

}  // namespace hydro::core
