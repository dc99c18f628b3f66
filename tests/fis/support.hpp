#pragma once
// Shared by the FIS tests: the shipped configs and reproducible random readings.
#include <array>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "hydro/fis/fis.hpp"

namespace hydro::fis::testing {

inline DosingFis load_dosing(const std::string& relative) {
  config::Issues issues;
  const auto root = config::load_json_file(std::string(HYDRO_SOURCE_DIR) + "/" + relative);
  auto fis = parse_dosing_fis(&root.at("fis"), "fis", issues);
  if (!fis) throw std::runtime_error(relative + ": " + issues.str());
  return std::move(*fis);
}
inline const DosingFis& paper() {
  static const DosingFis fis = load_dosing("config/paper.json");
  return fis;
}
inline const DosingFis& shipped() {
  static const DosingFis fis = load_dosing("config/hydroctl.json");
  return fis;
}

// Uniform over pH [0, 14] x TDS [0, tds_max] ppm.
inline std::vector<std::array<double, 2>> random_readings(std::size_t n, std::uint64_t seed,
                                                          double tds_max = 2000) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> ph(0, 14), tds(0, tds_max);
  std::vector<std::array<double, 2>> v(n);
  for (auto& x : v) x = {ph(rng), tds(rng)};
  return v;
}

}  // namespace hydro::fis::testing
