#pragma once
// `hydroctl fis tune` (fis_tune.cpp): fit the plant to a hydrod history and
// the FIS's pH output breakpoints to that plant.
#include <iosfwd>
#include <optional>
#include <string>

namespace hydro::tune {

struct TuneArgs {
  std::string history;                // --history DB
  std::optional<std::string> config;  // --config FILE (default /etc/hydroctl/hydroctl.json)
  std::optional<std::string> out;     // --out FILE: the tuned config
};

// The exit code: 0 ok, 1 bad database, config or too few doses.
int fis_tune(const TuneArgs& args, std::ostream& out, std::ostream& err);

}  // namespace hydro::tune
