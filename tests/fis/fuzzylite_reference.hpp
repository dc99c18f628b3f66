#pragma once
// The same FIS run by fuzzylite (the reference Mamdani library), written as
// FLL from our parsed definition, for the differential test and the benchmark.
#include <memory>
#include <span>
#include <string>

#include "hydro/fis/fis.hpp"

namespace fl {
class Engine;
}

namespace hydro::fis::testing {

// FLL text: Discrete terms from the point lists, min/min/max, Centroid at
// `resolution` samples per output.
std::string to_fll(const Fis& fis, int resolution);

class Fuzzylite {
 public:
  Fuzzylite(const Fis& fis, int resolution);
  ~Fuzzylite();
  Fuzzylite(const Fuzzylite&) = delete;
  Fuzzylite& operator=(const Fuzzylite&) = delete;
  // fuzzylite's NaN (no rule fired) is returned as NaN; callers map it.
  void infer(std::span<const double> inputs, std::span<double> outputs);

 private:
  std::unique_ptr<fl::Engine> engine_;
};

}  // namespace hydro::fis::testing
