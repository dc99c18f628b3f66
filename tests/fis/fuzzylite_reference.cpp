#include "fuzzylite_reference.hpp"

#include <fl/Headers.h>

#include <cctype>
#include <cstdio>
#include <sstream>
#include <stdexcept>

namespace hydro::fis::testing {
namespace {

std::string exact(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// fuzzylite's keywords are lower case; ours print upper case.
std::string lower_keywords(const std::string& rule) {
  std::istringstream in(rule);
  std::string word, out;
  while (in >> word) {
    for (const char* kw : {"IF", "THEN", "AND", "OR", "NOT", "IS"})
      if (word == kw)
        for (auto& c : word) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    out += (out.empty() ? "" : " ") + word;
  }
  return out;
}

void variable(std::ostringstream& f, const Variable& v) {
  f << "  enabled: true\n  range: " << exact(v.min) << ' ' << exact(v.max) << "\n  lock-range: false\n";
}
void terms(std::ostringstream& f, const Variable& v) {
  for (const auto& t : v.terms) {
    f << "  term: " << t.name << " Discrete";
    for (const auto& p : t.points) f << ' ' << exact(p.x) << ' ' << exact(p.mu);
    f << '\n';
  }
}

}  // namespace

std::string to_fll(const Fis& fis, int resolution) {
  std::ostringstream f;
  f << "Engine: hydro\n";
  for (const auto& v : fis.inputs()) {
    f << "InputVariable: " << v.name << '\n';
    variable(f, v);
    terms(f, v);
  }
  for (const auto& v : fis.outputs()) {
    f << "OutputVariable: " << v.name << '\n';
    variable(f, v);
    f << "  aggregation: Maximum\n  defuzzifier: Centroid " << resolution
      << "\n  default: nan\n  lock-previous: false\n";
    terms(f, v);
  }
  f << "RuleBlock: rules\n  enabled: true\n  conjunction: Minimum\n  disjunction: Maximum\n"
       "  implication: Minimum\n  activation: General\n";
  for (std::size_t r = 0; r < fis.rules().size(); ++r)
    f << "  rule: " << lower_keywords(fis.rule_text(r)) << '\n';
  return f.str();
}

Fuzzylite::Fuzzylite(const Fis& fis, int resolution)
    : engine_(fl::FllImporter().fromString(to_fll(fis, resolution))) {
  std::string status;
  if (!engine_->isReady(&status)) throw std::runtime_error("fuzzylite engine not ready: " + status);
}

Fuzzylite::~Fuzzylite() = default;

void Fuzzylite::infer(std::span<const double> inputs, std::span<double> outputs) {
  for (std::size_t i = 0; i < inputs.size(); ++i) engine_->getInputVariable(i)->setValue(inputs[i]);
  engine_->process();
  for (std::size_t o = 0; o < outputs.size(); ++o) outputs[o] = engine_->getOutputVariable(o)->getValue();
}

}  // namespace hydro::fis::testing
