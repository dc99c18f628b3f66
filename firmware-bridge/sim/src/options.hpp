#pragma once
// mega-sim's command line (documented in firmware-bridge/sim/README.md).
#include <optional>
#include <string>
#include <vector>

#include "hydro/sim/plant.hpp"

namespace hydro::sim {

struct Options {
  std::string elf;
  std::string pty;
  std::optional<std::string> control;
  double speed = 1.0;  // x real time; 0 = as fast as possible
  bool active_low = false;
  bool read_stdin = true;
  PlantOptions plant;
};

// Throws std::invalid_argument (options::UsageError) naming the option;
// nullopt after --help.
[[nodiscard]] std::optional<Options> parse_options(const std::vector<std::string>& args);
// The --help text, made from the same option rows.
[[nodiscard]] std::string usage();

}  // namespace hydro::sim
