#pragma once
// Rules and constants the controller's files share (controller*.cpp).
#include <cstdint>
#include <limits>
#include <optional>

#include "hydro/core/sensors.hpp"

namespace hydro::core::detail {

inline std::int64_t floor_div(std::int64_t a, std::int64_t b) {
  return a / b - ((a % b != 0) && ((a < 0) != (b < 0)) ? 1 : 0);
}

inline constexpr std::int64_t kHourMs = 3600 * 1000;
// The MCU times a pulse to the millisecond; this only absorbs its tick.
inline constexpr int kDoneToleranceMs = 20;
// Moves below these are the probe's noise, not a dose's response.
inline constexpr double kLearnMinPh = 0.02;
inline constexpr double kLearnMinPpm = 5.0;
// The "FIS answer" of a trim dose inside the band: the model alone sizes it.
inline constexpr double kTrimMs = std::numeric_limits<double>::min();
// The share of the learned response's predictions a dose may go beyond: its
// 1 - kFarTail reach is about the furthest a dose can plausibly move a
// working probe (probe_suspect; the step a dose's channel expects).
inline constexpr double kFarTail = 0.001;
// A dry bottle (bottle_empty_<pump>): kDryDoses automatic doses in a row,
// each of which the learned response was sure (its 2.5 % quantile) would
// move the reading by at least kDryMinStep* (5x the noise floor above), that
// moved it less than kDryFraction of that least move.
inline constexpr double kDryMinStepPh = 5 * kLearnMinPh;
inline constexpr double kDryMinStepPpm = 5 * kLearnMinPpm;
inline constexpr double kDryFraction = 0.25;
inline constexpr int kDryDoses = 2;
// The drift fits (drift.hpp): a settled reading's noise, and the mean
// drift and daily wave thought likely before any data (pH and ppm per
// day). The mean's prior is far wider than any crop's drift: a test rig's
// acid flux of hundreds of pH a day must be corrected for in the mixing
// wait from its first minutes.
inline constexpr double kDriftNoisePh = 0.015;
inline constexpr double kDriftNoisePpm = 4.0;
inline constexpr double kDriftPriorMeanPh = 1000.0;
inline constexpr double kDriftPriorWavePh = 0.5;
inline constexpr double kDriftPriorMeanPpm = 1e6;
inline constexpr double kDriftPriorWavePpm = 200.0;
// A predictive dose needs a drift this well known: fitted over about a day
// of readings, to tell it from the daily wave (data_days of kDriftKnownDays,
// or kDriftKnownShare of what a day of readings leaves under a shorter
// memory: m (1 - e^(-1/m)) for m days, 0.79 at the default 2), at least
// this fast, and DriftEstimator::kSigmas standard errors from none.
inline constexpr double kDriftKnownDays = 0.75;
inline constexpr double kDriftKnownShare = 0.96;
inline constexpr double kDriftMinPhPerDay = 0.02;
// A settled reading further than this from the drift fit's line (and this
// many times its scatter) is a spike; this many in a row are a step.
inline constexpr double kOutlierMinPh = 0.08;
inline constexpr double kOutlierMinPpm = 30.0;
inline constexpr double kOutlierSigmas = 6.0;
inline constexpr int kOutliersForStep = 3;
// The smallest swing about the centre a predictive dose keeps: a few times
// a settled reading's noise.
inline constexpr double kMinSwingPh = 0.05;
// Off the centre by this share of the room to the guarded edge, pH is
// dosed back to the centre whatever the drift (predictive dosing).
inline constexpr double kCentreHoldShare = 0.4;
// An aimed dose (held near the centre) counts towards no_effect only when
// the model was sure (its 2.5 % quantile) it moves pH at least this much.
inline constexpr double kAimedJudgedMinPh = 2 * kLearnMinPh;
// A predictive dose reverses the last pH dose only for a drift that would
// take pH past the edge margin within this many hours.
inline constexpr std::int64_t kReversalLookaheadH = 12;
// A minimum pulse out of band may take this chance of passing the far edge.
inline constexpr double kMinPulseRisk = 0.15;

// The firmware flags an input within 2 counts of a rail as NA; the same rule
// here keeps a firmware without that check from feeding rail values.
inline std::optional<double> volts_of(std::optional<int> adc, double vref_v) {
  if (!adc || *adc <= 2 || *adc >= 1021) return std::nullopt;
  return adc_to_volts(*adc, vref_v);
}

}  // namespace hydro::core::detail
