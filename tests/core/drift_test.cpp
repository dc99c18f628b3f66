// The drift estimator against readings of a known drift (docs/control.md,
// "Drift"): the mean rate, the daily wave, stretches broken by doses, and
// forgetting.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <numbers>
#include <random>

#include "hydro/core/drift.hpp"

namespace hydro::core {
namespace {

constexpr std::int64_t kDayMs = 86'400'000;
constexpr std::int64_t kStepMs = 65'000;  // a decision every recheck_s + settling
constexpr double kNoise = 0.015;

// Feeds readings of level(t_days) + noise, with a dose every `dose_every_h`
// hours that moves the level by `dose_move` (a new stretch).
struct Feed {
  std::function<double(double)> level;
  double dose_every_h = 4;
  double dose_move = -0.2;
  std::mt19937 rng{7};
  double offset = 0;
  void run(DriftEstimator& d, std::int64_t from_ms, std::int64_t to_ms) {
    std::normal_distribution<double> noise(0.0, kNoise);
    const auto dose_ms = static_cast<std::int64_t>(dose_every_h * 3'600'000);
    for (std::int64_t t = from_ms; t < to_ms; t += kStepMs) {
      if (t / dose_ms != (t + kStepMs) / dose_ms) {
        d.break_stretch();
        offset += dose_move;
        continue;
      }
      d.add(t, level(static_cast<double>(t) / kDayMs) + offset + noise(rng));
    }
  }
};

TEST(Drift, NoDataMeansNoDriftWithThePriorsWidth) {  // the mean's prior: 1 pH/day
  const DriftEstimator d(kNoise, 2.0, 1.0, 0.5);
  EXPECT_DOUBLE_EQ(d.mean().per_day, 0.0);
  EXPECT_NEAR(d.mean().sd_per_day, 1.0, 1e-9);
  EXPECT_DOUBLE_EQ(d.mean().data_days, 0.0);
}

TEST(Drift, ASteadyDriftIsFoundThroughDosesThatMoveTheLevel) {
  DriftEstimator d(kNoise, 2.0, 1.0, 0.5);
  Feed feed{[](double t) { return 6.0 + 0.2 * t; }};
  feed.run(d, 0, kDayMs);
  const auto m = d.mean();
  // The doses move the level down by 0.2 every 4 h; a fit across them
  // would see a falling pH. Within the stretches it rises by 0.2 a day.
  EXPECT_NEAR(m.per_day, 0.2, 0.03);
  EXPECT_LT(m.sd_per_day, 0.03);
  EXPECT_GT(m.data_days, 0.75);  // a day, forgetting at 2 days: 2 (1 - e^-0.5)
  EXPECT_NEAR(d.change(kDayMs, kDayMs / 4), 0.05, 0.02);
}

TEST(Drift, TheDailyWaveIsFoundAndIntegrated) {
  DriftEstimator d(kNoise, 3.0, 1.0, 0.5);
  // rate = 0.1 + 0.3 cos(2 pi t): faster by day, reversed by night.
  const double w = 2 * std::numbers::pi;
  Feed feed{[w](double t) { return 6.0 + 0.1 * t + 0.3 * std::sin(w * t) / w; }};
  feed.run(d, 0, 3 * kDayMs);
  EXPECT_NEAR(d.mean().per_day, 0.1, 0.03);
  for (const double at : {3.0, 3.25, 3.5, 3.75}) {
    const double truth = 0.1 + 0.3 * std::cos(w * at);
    EXPECT_NEAR(d.rate_at(static_cast<std::int64_t>(at * kDayMs)), truth, 0.06) << "at day " << at;
  }
  // From midnight, six hours: 0.1 * 0.25 + 0.3 / w * sin(w / 4).
  EXPECT_NEAR(d.change(3 * kDayMs, kDayMs / 4), 0.025 + 0.3 / w, 0.015);
}

TEST(Drift, ADriftThatTurnsIsFollowedWithinItsMemory) {
  DriftEstimator d(kNoise, 1.0, 1.0, 0.5);
  Feed feed{[](double t) { return t < 3 ? 6.0 + 0.2 * t : 6.6 - 0.2 * (t - 3); }};
  feed.run(d, 0, 3 * kDayMs);
  EXPECT_NEAR(d.mean().per_day, 0.2, 0.04);
  feed.run(d, 3 * kDayMs, 6 * kDayMs);
  EXPECT_NEAR(d.mean().per_day, -0.2, 0.05);
}

TEST(Drift, NoisyReadingsWidenTheUncertainty) {
  DriftEstimator quiet(kNoise, 2.0, 1.0, 0.5), noisy(kNoise, 2.0, 1.0, 0.5);
  Feed a{[](double t) { return 6.0 + 0.1 * t; }};
  a.run(quiet, 0, kDayMs / 2);
  std::mt19937 rng(3);
  std::normal_distribution<double> big(0.0, 10 * kNoise);
  for (std::int64_t t = 0; t < kDayMs / 2; t += kStepMs)
    noisy.add(t, 6.0 + 0.1 * static_cast<double>(t) / kDayMs + big(rng));
  EXPECT_GT(noisy.mean().sd_per_day, 3 * quiet.mean().sd_per_day);
}

TEST(Drift, OnlyADriftEveryStretchShowsIsConsistent) {
  DriftEstimator steady(kNoise, 2.0, 1000.0, 0.5);
  Feed feed{[](double t) { return 6.0 + 2.0 * t; }, 1.0};
  feed.run(steady, 0, kDayMs / 4);
  EXPECT_TRUE(steady.consistent());
  // Flat stretches, then one in which the probe slides into other water:
  // the fit may call that a drift; no stretch before bears it out.
  DriftEstimator flat(kNoise, 2.0, 1000.0, 0.5);
  Feed still{[](double) { return 6.0; }, 1.0};
  still.run(flat, 0, kDayMs / 4);
  for (int i = 0; i < 10; ++i) flat.add(kDayMs / 4 + i * kStepMs, 6.0 - 0.05 * i);
  EXPECT_FALSE(flat.consistent());
}

TEST(Drift, AClockSteppedBackAndResetAreHarmless) {
  DriftEstimator d(kNoise, 2.0, 1.0, 0.5);
  Feed feed{[](double t) { return 6.0 + 0.2 * t; }};
  feed.run(d, kDayMs, 2 * kDayMs);
  d.add(kDayMs / 2, 6.1);  // the clock stepped back half a day
  EXPECT_TRUE(std::isfinite(d.mean().per_day));
  EXPECT_TRUE(std::isfinite(d.change(2 * kDayMs, 3'600'000)));
  d.reset();
  EXPECT_DOUBLE_EQ(d.mean().per_day, 0.0);
  EXPECT_DOUBLE_EQ(d.mean().data_days, 0.0);
}

}  // namespace
}  // namespace hydro::core
