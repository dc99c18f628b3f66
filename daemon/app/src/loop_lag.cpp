#include "hydro/app/loop_lag.hpp"

#include <algorithm>
#include <cmath>

namespace hydro::app {

void LoopLag::record(double lag_ms) {
  lag_ms = std::max(0.0, lag_ms);
  const auto bucket = std::min<double>(kBuckets - 1, std::ceil(lag_ms));
  ++counts_[static_cast<std::size_t>(bucket)];
  ++samples_;
  if (lag_ms > 100) ++over_100ms_;
  max_ms_ = std::max(max_ms_, lag_ms);
}

double LoopLag::quantile_ms(double q) const {
  if (samples_ == 0) return 0;
  const auto want = static_cast<std::int64_t>(std::ceil(q * static_cast<double>(samples_)));
  std::int64_t seen = 0;
  for (int i = 0; i < kBuckets; ++i) {
    seen += counts_[static_cast<std::size_t>(i)];
    if (seen >= want) return i == kBuckets - 1 ? max_ms_ : i;
  }
  return max_ms_;
}

nlohmann::json LoopLag::to_json() const {
  return {{"samples", samples_},
          {"max_ms", std::round(max_ms_ * 10) / 10},
          {"p99_ms", quantile_ms(0.99)},
          {"over_100ms", over_100ms_}};
}

}  // namespace hydro::app
