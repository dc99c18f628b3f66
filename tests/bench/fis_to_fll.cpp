// Writes a config's FIS as FLL (fuzzylite's format, the same translation the
// differential test and bench_fis use), so the fuzzylite CLI can run the same
// FIS in tests/bench/batch_vs_fuzzylite.sh.
//   fis-to-fll CONFIG.json [RESOLUTION]      (FLL on stdout; resolution 100)
#include <cstdlib>
#include <iostream>
#include <string>

#include "../fis/fuzzylite_reference.hpp"
#include "hydro/common/config_reader.hpp"
#include "hydro/fis/fis.hpp"

int main(int argc, char** argv) {
  if (argc < 2 || argc > 3) {
    std::cerr << "usage: fis-to-fll CONFIG.json [RESOLUTION]\n";
    return 2;
  }
  try {
    const auto root = hydro::config::load_json_file(argv[1]);
    hydro::config::Issues issues;
    const auto fis = hydro::fis::parse_dosing_fis(root.contains("fis") ? &root["fis"] : nullptr, "fis", issues);
    for (const auto& e : issues.errors()) std::cerr << argv[1] << ": " << e.str() << '\n';
    if (!fis) return 1;
    std::cout << hydro::fis::testing::to_fll(fis->fis(), argc == 3 ? std::atoi(argv[2]) : 100);
  } catch (const std::exception& e) {
    std::cerr << e.what() << '\n';
    return 1;
  }
  return 0;
}
