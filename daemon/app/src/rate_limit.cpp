#include "hydro/app/rate_limit.hpp"

#include <algorithm>
#include <cmath>

namespace hydro::app {

bool RateLimit::allow(std::int64_t mono_ms) {
  if (started_) {
    // A clock that went back refills nothing.
    const auto dt_ms = std::max<std::int64_t>(0, mono_ms - last_ms_);
    tokens_ = std::min(burst_, tokens_ + per_s_ * static_cast<double>(dt_ms) / 1000.0);
  }
  started_ = true;
  last_ms_ = mono_ms;
  if (tokens_ < 1.0) return false;
  tokens_ -= 1.0;
  return true;
}

std::int64_t RateLimit::ms_until_next() const {
  if (tokens_ >= 1.0) return 0;
  return static_cast<std::int64_t>(std::ceil((1.0 - tokens_) / per_s_ * 1000.0));
}

}  // namespace hydro::app
