#pragma once
// How late the control loop runs its timers: the one figure that says whether
// anything blocked it (a disk, a lock, a flood of commands). hydrod wakes a
// timer every kPeriod and records how far past its deadline it ran. The
// firmware turns every relay off and latches FAILSAFE after 5 s of host
// silence, so `status` shows it (loop): a stall is seen before it costs a
// dose, and benchmarks read it. Pure: lags in, figures out.
#include <array>
#include <chrono>
#include <cstdint>

#include <nlohmann/json.hpp>

namespace hydro::app {

class LoopLag {
 public:
  static constexpr std::chrono::milliseconds kPeriod{50};

  void record(double lag_ms);
  // {"samples", "max_ms", "p99_ms", "over_100ms"} since hydrod started.
  [[nodiscard]] nlohmann::json to_json() const;
  [[nodiscard]] double max_ms() const { return max_ms_; }
  // The smallest bucket bound at or below which `q` of the samples lie (ms).
  [[nodiscard]] double quantile_ms(double q) const;

 private:
  // 1 ms buckets up to 1 s, then one for everything later.
  static constexpr int kBuckets = 1001;
  std::array<std::int64_t, kBuckets> counts_{};
  std::int64_t samples_ = 0;
  std::int64_t over_100ms_ = 0;
  double max_ms_ = 0;
};

}  // namespace hydro::app
