// JSON -> FIS validation: one case per error, each asserting the exact path.
#include <gtest/gtest.h>

#include <functional>
#include <nlohmann/json.hpp>

#include "support.hpp"

namespace {

using nlohmann::json;

json paper_json() {
  return hydro::config::load_json_file(std::string(HYDRO_SOURCE_DIR) + "/config/paper.json").at("fis");
}

struct Case {
  const char* name;
  std::function<void(json&)> mutate;
  const char* error;  // the first error, "path: message"
};

TEST(FisConfig, EveryValidationErrorNamesItsPath) {
  const double inf = std::numeric_limits<double>::infinity();
  const Case cases[] = {
      {"unknown key at the top", [](json& f) { f["defuzzifier"] = "centroid"; },
       "fis.defuzzifier: unknown key"},
      {"unknown key in a variable", [](json& f) { f["inputs"][0]["colour"] = "red"; },
       "fis.inputs[0].colour: unknown key"},
      {"unknown key in a term", [](json& f) { f["inputs"][1]["terms"][0]["shape"] = "tri"; },
       "fis.inputs[1].terms[0].shape: unknown key"},
      {"section not an object", [](json& f) { f = json::array(); }, "fis: must be an object, not array"},
      {"inputs missing", [](json& f) { f.erase("inputs"); }, "fis.inputs: is required"},
      {"inputs empty", [](json& f) { f["inputs"] = json::array(); }, "fis.inputs: must list at least one input"},
      {"outputs not an array", [](json& f) { f["outputs"] = 3; }, "fis.outputs: must be an array, not number"},
      {"name missing", [](json& f) { f["outputs"][2].erase("name"); }, "fis.outputs[2].name: is required"},
      {"name not an identifier", [](json& f) { f["inputs"][0]["name"] = "p h"; },
       "fis.inputs[0].name: 'p h' must be an identifier (letters, digits, _; not starting with a digit)"},
      {"name is a keyword", [](json& f) { f["outputs"][0]["terms"][0]["name"] = "Not"; },
       "fis.outputs[0].terms[0].name: 'Not' is a rule keyword and cannot be a name"},
      {"duplicate variable", [](json& f) { f["outputs"][1]["name"] = "ph"; },
       "fis.outputs[1].name: duplicate variable name 'ph' (also fis.inputs[0].name)"},
      {"duplicate term", [](json& f) { f["inputs"][1]["terms"][2]["name"] = "very_low"; },
       "fis.inputs[1].terms[2].name: duplicate term name 'very_low' (also terms[0])"},
      {"universe empty", [](json& f) { f["inputs"][0]["max"] = 0; },
       "fis.inputs[0].max: must be greater than min (0), got 0"},
      {"universe infinite", [&](json& f) { f["inputs"][0]["max"] = inf; },
       "fis.inputs[0].max: must be a finite number"},
      {"no terms", [](json& f) { f["inputs"][0]["terms"] = json::array(); },
       "fis.inputs[0].terms: must list at least one term"},
      {"point not a pair", [](json& f) { f["inputs"][0]["terms"][0]["points"][1] = {1, 1, 1}; },
       "fis.inputs[0].terms[0].points[1]: must be [x, mu] (two numbers), got [1,1,1]"},
      {"point not numbers", [](json& f) { f["inputs"][0]["terms"][0]["points"][1] = {"1", 1}; },
       "fis.inputs[0].terms[0].points[1]: must be [x, mu] (two numbers), got [\"1\",1]"},
      {"x decreasing", [](json& f) { f["inputs"][1]["terms"][2]["points"][3] = {1300, 0}; },
       "fis.inputs[1].terms[2].points[3]: x must not decrease (1300 after 1400)"},
      {"x outside the universe", [](json& f) { f["inputs"][0]["terms"][4]["points"][2] = {15, 1}; },
       "fis.inputs[0].terms[4].points[2]: x = 15 is outside the universe [0, 14]"},
      {"mu above 1", [](json& f) { f["outputs"][1]["terms"][1]["points"][1] = {1800, 1.5}; },
       "fis.outputs[1].terms[1].points[1]: mu must be within [0, 1], got 1.5"},
      {"mu negative", [](json& f) { f["inputs"][0]["terms"][0]["points"][0] = {0, -0.1}; },
       "fis.inputs[0].terms[0].points[0]: mu must be within [0, 1], got -0.1"},
      {"three points on one x", [](json& f) { f["inputs"][1]["terms"][2]["points"].push_back({1400, 1}); },
       "fis.inputs[1].terms[2].points[4]: at most two points may share x = 1400 (a vertical step)"},
      {"one point", [](json& f) { f["inputs"][0]["terms"][1]["points"] = {{4, 1}}; },
       "fis.inputs[0].terms[1].points: must have 2 to 64 points, has 1"},
      {"output term without area", [](json& f) { f["outputs"][2]["terms"][0]["points"] = {{0, 0}, {8000, 0}}; },
       "fis.outputs[2].terms[0]: is 0 over the whole universe, so a rule choosing it has no centroid"},
      {"rules missing", [](json& f) { f.erase("rules"); }, "fis.rules: is required"},
      {"rules empty", [](json& f) { f["rules"] = json::array(); }, "fis.rules: must contain at least one rule"},
      {"rule not a string", [](json& f) { f["rules"][3] = 4; }, "fis.rules[3]: must be a string, not number"},
      {"rule unknown term", [](json& f) { f["rules"][2] = "IF ph IS strong_acid AND tds IS high THEN ph_up IS slow"; },
       "fis.rules[2]: column 33: unknown term 'high' of tds (terms: very_low, low, normal)"},
      {"hydrod input missing", [](json& f) { f["inputs"][1]["name"] = "ec"; },
       "fis.rules[0]: column 26: unknown input variable 'tds' (inputs: ph, ec)"},
      {"hydrod output missing",
       [](json& f) {
         f["outputs"].erase(2);
         f["rules"] = {"IF ph IS normal THEN ph_up IS fast AND ph_down IS fast"};
       },
       "fis.outputs: needs a variable named 'ab_mix' (hydrod uses ph_up, ph_down, ab_mix)"},
      {"extra output",
       [](json& f) {
         json water = f["outputs"][0];
         water["name"] = "water";
         f["outputs"].push_back(water);
       },
       "fis.outputs[3].name: 'water' is not one hydrod knows (ph_up, ph_down, ab_mix)"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    json fis = paper_json();
    c.mutate(fis);
    hydro::config::Issues issues;
    EXPECT_FALSE(hydro::fis::parse_dosing_fis(&fis, "fis", issues));
    ASSERT_FALSE(issues.errors().empty());
    EXPECT_EQ(issues.errors()[0].str(), c.error) << issues.str();
  }
}

TEST(FisConfig, NonFiniteNumbersFromCodeAreRejected) {
  hydro::fis::Definition def = hydro::fis::testing::paper().fis().definition();
  def.inputs[0].terms[0].points[1].x = std::nan("");
  def.outputs[0].min = -INFINITY;
  hydro::config::Issues issues;
  EXPECT_FALSE(hydro::fis::Fis::build(def, "fis", issues));
  ASSERT_GE(issues.errors().size(), 2u) << issues.str();
  EXPECT_EQ(issues.errors()[0].str(), "fis.inputs[0].terms[0].points[1]: x must be a finite number");
  EXPECT_EQ(issues.errors()[1].str(), "fis.outputs[0].min: must be a finite number");
}

TEST(FisConfig, AllErrorsAtOnceAndNothingBuilt) {
  json fis = paper_json();
  fis["inputs"][0]["terms"][0]["points"][1] = {0.5, 2};
  fis["outputs"][0]["typo"] = 1;
  fis["rules"][0] = 7;
  hydro::config::Issues issues;
  EXPECT_FALSE(hydro::fis::parse_fis(&fis, "fis", issues));
  EXPECT_EQ(issues.errors().size(), 2u) << issues.str();  // shape errors; meaning is checked after
}

TEST(FisConfig, ShippedConfigsAreCleanAndTheDefaultIsTheShippedOne) {
  for (const char* file : {"config/paper.json", "config/hydroctl.json"}) {
    const json root = hydro::config::load_json_file(std::string(HYDRO_SOURCE_DIR) + "/" + file);
    hydro::config::Issues issues;
    EXPECT_TRUE(hydro::fis::parse_dosing_fis(&root.at("fis"), "fis", issues)) << file << issues.str();
    EXPECT_TRUE(issues.warnings().empty()) << file;
  }
  const json root = hydro::config::load_json_file(std::string(HYDRO_SOURCE_DIR) + "/config/hydroctl.json");
  EXPECT_EQ(hydro::fis::default_fis_json(), root.at("fis"));
  hydro::config::Issues issues;
  const auto absent = hydro::fis::parse_dosing_fis(nullptr, "fis", issues);
  ASSERT_TRUE(absent) << issues.str();
  EXPECT_EQ(absent->fis().definition().rules, hydro::fis::testing::shipped().fis().definition().rules);
}

}  // namespace
