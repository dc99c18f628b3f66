// Rule text: what parses to what, and what is rejected with which column.
#include <gtest/gtest.h>

#include "support.hpp"

namespace {

using hydro::fis::Definition;
using hydro::fis::Fis;

Definition base(std::vector<std::string> rules) {
  Definition def;
  def.inputs = {{"ph", "pH", "pH", 0, 14, {{"acid", {{0, 1}, {7, 0}}}, {"base", {{7, 0}, {14, 1}}}}},
                {"tds", "ppm", "TDS", 0, 2000, {{"low", {{0, 1}, {1000, 0}}}}}};
  def.outputs = {{"up", "ms", "up", 0, 100, {{"fast", {{0, 1}, {100, 0}}}}},
                 {"down", "ms", "down", 0, 100, {{"fast", {{0, 1}, {100, 0}}}}}};
  def.rules = std::move(rules);
  return def;
}

struct Good {
  const char* text;
  const char* canonical;
  double ph, tds, strength;  // strength of the rule at (ph, tds)
};

TEST(FisRules, ParseAndEvaluate) {
  // acid(3.5) = 0.5, base(3.5) = 0, low(250) = 0.75.
  const Good cases[] = {
      {"IF ph IS acid THEN up IS fast", "IF ph IS acid THEN up IS fast", 3.5, 250, 0.5},
      {"if ph is acid and tds is low then up is fast and down is fast",
       "IF ph IS acid AND tds IS low THEN up IS fast AND down IS fast", 3.5, 250, 0.5},
      {"If ph Is acid Or tds iS low Then up iS fast", "IF ph IS acid OR tds IS low THEN up IS fast",
       3.5, 250, 0.75},
      {"IF ph IS NOT acid THEN up IS fast", "IF ph IS NOT acid THEN up IS fast", 3.5, 250, 0.5},
      {"IF NOT ph IS acid AND tds IS low THEN up IS fast", "IF NOT ph IS acid AND tds IS low THEN up IS fast",
       3.5, 250, 0.5},
      // AND binds tighter than OR; parentheses override.
      {"IF ph IS base AND tds IS low OR ph IS acid THEN up IS fast",
       "IF ph IS base AND tds IS low OR ph IS acid THEN up IS fast", 3.5, 250, 0.5},
      {"IF ph IS base AND (tds IS low OR ph IS acid) THEN up IS fast",
       "IF ph IS base AND (tds IS low OR ph IS acid) THEN up IS fast", 3.5, 250, 0},
      {"IF NOT (ph IS base OR tds IS low) THEN up IS fast",
       "IF NOT (ph IS base OR tds IS low) THEN up IS fast", 3.5, 250, 0.25},
      {"  IF((ph IS acid))THEN up IS fast  ", "IF ph IS acid THEN up IS fast", 3.5, 250, 0.5},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.text);
    hydro::config::Issues issues;
    auto fis = Fis::build(base({c.text}), "fis", issues);
    ASSERT_TRUE(fis) << issues.str();
    EXPECT_EQ(fis->rule_text(0), c.canonical);
    const std::array<double, 2> in{c.ph, c.tds};
    EXPECT_NEAR(fis->explain(in).rule_strengths[0], c.strength, 1e-12);
    // The canonical text parses back to the same rule.
    auto again = Fis::build(base({fis->rule_text(0)}), "fis", issues);
    ASSERT_TRUE(again);
    EXPECT_EQ(again->rule_text(0), c.canonical);
  }
}

struct Bad {
  std::string text;
  std::string error;  // exact message after "fis.rules[1]: "
};

// "IF " + open x n + "ph IS acid" + close x n + " THEN up IS fast"
std::string nested(std::size_t n, const std::string& open, const std::string& close) {
  std::string r = "IF ";
  for (std::size_t i = 0; i < n; ++i) r += open;
  r += "ph IS acid";
  for (std::size_t i = 0; i < n; ++i) r += close;
  return r + " THEN up IS fast";
}

TEST(FisRules, ErrorsNameRuleAndColumn) {
  const Bad cases[] = {
      {"ph IS acid THEN up IS fast", "column 1: a rule starts with IF, found 'ph'"},
      {"IF pH IS acid THEN up IS fast", "column 4: unknown input variable 'pH' (inputs: ph, tds)"},
      {"IF ph IS sour THEN up IS fast", "column 10: unknown term 'sour' of ph (terms: acid, base)"},
      {"IF ph acid THEN up IS fast", "column 7: expected IS after 'ph', found 'acid'"},
      {"IF ph IS acid up IS fast", "column 15: expected AND, OR or THEN, found 'up'"},
      {"IF ph IS acid THEN", "column 19: expected an output variable, found the end of the rule"},
      {"IF ph IS acid THEN ph IS acid", "column 20: 'ph' is not an output variable here"},
      {"IF up IS fast THEN up IS fast", "column 4: 'up' is not an input variable here"},
      {"IF ph IS acid THEN up IS fast AND up IS fast", "column 35: output 'up' is set twice in this rule"},
      {"IF ph IS acid THEN up IS NOT fast", "column 26: expected a term of up, found 'NOT'"},
      {"IF (ph IS acid THEN up IS fast", "column 16: expected AND, OR or ')', found 'THEN'"},
      {"IF ph IS acid THEN up IS fast OR down IS fast", "column 31: expected AND or the end of the rule, found 'OR'"},
      {"IF ph IS acid; THEN up IS fast", "column 14: unexpected character ';'"},
      {"", "column 1: a rule starts with IF, found the end of the rule"},
      // Recursion is bounded: 50,000 '(' or 100,000 NOT overflowed the stack.
      {nested(50000, "(", ")"), "column 36: nested deeper than 32 levels of '(' and NOT, found '('"},
      {nested(100000, "NOT ", ""), "column 132: nested deeper than 32 levels of '(' and NOT, found 'NOT'"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.text);
    hydro::config::Issues issues;
    EXPECT_FALSE(Fis::build(base({"IF ph IS acid THEN up IS fast", c.text}), "fis", issues));
    ASSERT_EQ(issues.errors().size(), 1u) << issues.str();
    EXPECT_EQ(issues.errors()[0].str(), "fis.rules[1]: " + c.error);
  }
}

TEST(FisRules, ThirtyTwoLevelsOfNestingParse) {
  for (const auto& rule : {nested(32, "(", ")"), nested(32, "NOT ", ""),
                           nested(16, "NOT (", ")")}) {
    SCOPED_TRACE(rule);
    hydro::config::Issues issues;
    EXPECT_TRUE(Fis::build(base({"IF ph IS acid THEN up IS fast", rule}), "fis", issues))
        << issues.str();
  }
}

TEST(FisRules, UnusedTermsAreWarnings) {
  hydro::config::Issues issues;
  ASSERT_TRUE(Fis::build(base({"IF ph IS acid THEN up IS fast"}), "fis", issues));
  ASSERT_EQ(issues.warnings().size(), 3u);
  EXPECT_EQ(issues.warnings()[0].str(), "fis.inputs[0].terms[1]: not used by any rule");
  EXPECT_EQ(issues.warnings()[1].str(), "fis.inputs[1].terms[0]: not used by any rule");
  EXPECT_EQ(issues.warnings()[2].str(), "fis.outputs[1].terms[0]: not used by any rule");
}

}  // namespace
