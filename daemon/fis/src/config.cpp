// JSON -> Definition (shape and types only); Fis::build checks the meaning.
#include <nlohmann/json.hpp>

#include "hydro/fis/fis.hpp"

namespace hydro::fis {

using config::Issues;
using config::ObjectReader;
using config::index;
using config::join;
using nlohmann::json;

extern const char* const kDefaultConfigText;  // generated from config/hydroctl.json

namespace {

// Universes are physical ranges; anything beyond this is a typo.
constexpr double kLimit = 1e12;

std::vector<Point> read_points(const json* arr, const std::string& path, Issues& issues) {
  std::vector<Point> out;
  if (arr == nullptr) return out;
  for (std::size_t k = 0; k < arr->size(); ++k) {
    const json& p = (*arr)[k];
    if (!p.is_array() || p.size() != 2 || !p[0].is_number() || !p[1].is_number()) {
      issues.error(index(path, k), "must be [x, mu] (two numbers), got " + p.dump());
      continue;
    }
    out.push_back({p[0].get<double>(), p[1].get<double>()});
  }
  return out;
}

std::vector<Variable> read_variables(ObjectReader& fis, const char* key, Issues& issues) {
  std::vector<Variable> out;
  const json* arr = fis.array(key, true);
  if (arr == nullptr) return out;
  const std::string base = fis.child_path(key);
  for (std::size_t i = 0; i < arr->size(); ++i) {
    ObjectReader v(&(*arr)[i], index(base, i), issues);
    if (!v.present()) continue;
    Variable var;
    var.name = v.required_string("name");
    var.unit = v.string("unit", "");
    var.label = v.string("label", var.name, false);
    var.min = v.required_number("min", -kLimit, kLimit);
    var.max = v.required_number("max", -kLimit, kLimit);
    if (const json* terms = v.array("terms", true)) {
      const std::string tbase = v.child_path("terms");
      for (std::size_t j = 0; j < terms->size(); ++j) {
        ObjectReader t(&(*terms)[j], index(tbase, j), issues);
        if (!t.present()) continue;
        Term term;
        term.name = t.required_string("name");
        term.points = read_points(t.array("points", true), t.child_path("points"), issues);
        t.finish();
        var.terms.push_back(std::move(term));
      }
    }
    v.finish();
    out.push_back(std::move(var));
  }
  return out;
}

}  // namespace

const json& default_fis_json() {
  static const json fis = [] {
    json root = config::parse_json_text(kDefaultConfigText, "config/hydroctl.json (built in)");
    return root.at("fis");
  }();
  return fis;
}

std::optional<Fis> parse_fis(const json* section, const std::string& path, Issues& issues) {
  if (section == nullptr) section = &default_fis_json();
  const std::size_t errors_before = issues.errors().size();
  ObjectReader r(section, path, issues);
  if (!r.present()) return std::nullopt;
  Definition def;
  def.inputs = read_variables(r, "inputs", issues);
  def.outputs = read_variables(r, "outputs", issues);
  if (const json* rules = r.array("rules", true)) {
    for (std::size_t i = 0; i < rules->size(); ++i) {
      const json& rule = (*rules)[i];
      if (!rule.is_string()) {
        issues.error(index(r.child_path("rules"), i),
                     std::string("must be a string, not ") + rule.type_name());
        continue;
      }
      def.rules.push_back(rule.get<std::string>());
    }
  }
  r.finish();
  if (issues.errors().size() != errors_before) return std::nullopt;
  return Fis::build(std::move(def), path, issues);
}

std::optional<DosingFis> parse_dosing_fis(const json* section, const std::string& path,
                                          Issues& issues) {
  auto fis = parse_fis(section, path, issues);
  if (!fis) return std::nullopt;
  return DosingFis::from(std::move(*fis), path, issues);
}

}  // namespace hydro::fis
