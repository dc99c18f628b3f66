#pragma once
// `hydroctl flash`: writes the hydro-bridge firmware to the Mega 2560 with
// avrdude, by the recipe of firmware-bridge/README.md.
#include <string>
#include <vector>

#include "commands.hpp"

namespace hydro::cli {

// avrdude's command line for writing `hex` through the Mega's stock
// stk500v2 bootloader on `port` (tests/hydroctl checks it against the README).
std::vector<std::string> avrdude_command(const std::string& port, const std::string& hex);


}  // namespace hydro::cli
