#pragma once
// Number formatting, order statistics and table heads shared by the first-tank and the
// grow reports (report.cpp, grow.cpp).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ostream>
#include <string>
#include <vector>

#include "hydro/bench/bench.hpp"

namespace hydro::bench {

inline double pct(int n, int of) { return of == 0 ? 0.0 : 100.0 * n / of; }

inline double quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto i = static_cast<std::size_t>(pos);
  const double frac = pos - static_cast<double>(i);
  return i + 1 < v.size() ? v[i] + frac * (v[i + 1] - v[i]) : v[i];
}

// "-" for NaN (a figure that does not apply).
inline std::string f(double v, int decimals) {
  if (std::isnan(v)) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

// A Markdown table's head: the leading columns, then one per available policy.
inline void policy_columns(std::ostream& o, const BenchResult& r, const std::string& lead, int lead_columns) {
  o << lead;
  for (std::size_t p = 0; p < r.policies.size(); ++p)
    if (r.unavailable[p].empty()) o << " " << r.policies[p] << " |";
  o << "\n|";
  for (int c = 0; c < lead_columns; ++c) o << "---|";
  for (std::size_t p = 0; p < r.policies.size(); ++p)
    if (r.unavailable[p].empty()) o << "---|";
  o << "\n";
}

}  // namespace hydro::bench
