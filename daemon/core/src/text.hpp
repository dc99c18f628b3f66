#pragma once
// Small helpers shared by the controller's source files (not part of the API).
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>

namespace hydro::core::detail {

inline std::string fixed(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}
inline std::string num(double v) { return fixed(v, v == std::floor(v) ? 0 : 2); }

inline std::int64_t seconds_ms(double s) {
  return static_cast<std::int64_t>(std::llround(s * 1000.0));
}

}  // namespace hydro::core::detail
