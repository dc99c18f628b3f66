#include <iostream>

#include "hydro/bench/cli.hpp"

int main(int argc, char** argv) {
  return hydro::bench::run_cli(std::vector<std::string>(argv + 1, argv + argc), HYDRO_SOURCE_DIR, std::cout,
                               std::cerr);
}
