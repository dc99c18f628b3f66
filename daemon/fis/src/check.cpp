#include "check.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <utility>
#include <variant>

#include "rule_parser.hpp"

namespace hydro::fis::detail {

using config::Issues;
using config::index;
using config::join;

namespace {

std::string num(double v) {
  std::ostringstream ss;
  ss << v;
  return ss.str();
}

bool identifier(const std::string& s) {
  if (s.empty() || !(std::isalpha(static_cast<unsigned char>(s[0])) || s[0] == '_')) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
  });
}

void check_name(const std::string& name, const std::string& path, Issues& issues) {
  if (!identifier(name))
    issues.error(path, "'" + name + "' must be an identifier (letters, digits, _; not starting with a digit)");
  else if (is_keyword(name))
    issues.error(path, "'" + name + "' is a rule keyword and cannot be a name");
}

// Area of a term clipped to [lo, hi] (trapezoids between breakpoints).
double term_area(const Term& t, double lo, double hi) {
  double area = 0;
  double x = lo, y = t.mu_right(lo);
  auto step_to = [&](double nx) {
    if (nx <= x) return;
    const double ny = t.mu(nx);
    area += (nx - x) * (y + ny) / 2;
    x = nx;
    y = t.mu_right(nx);
  };
  for (const auto& p : t.points)
    if (p.x > lo && p.x < hi) step_to(p.x);
  step_to(hi);
  return area;
}

// The points of one term; false if any is wrong.
bool check_points(const Term& t, const Variable& v, const std::string& ppath, Issues& issues) {
  if (t.points.size() < 2 || t.points.size() > kMaxPoints) {
    issues.error(ppath, "must have 2 to " + std::to_string(kMaxPoints) + " points, has " +
                            std::to_string(t.points.size()));
    return false;
  }
  bool points_ok = true;
  for (std::size_t k = 0; k < t.points.size(); ++k) {
    const Point& pt = t.points[k];
    const std::string pp = index(ppath, k);
    auto bad = [&](std::string msg) {
      issues.error(pp, std::move(msg));
      points_ok = false;
    };
    if (!std::isfinite(pt.x)) bad("x must be a finite number");
    else if (pt.x < v.min || pt.x > v.max)
      bad("x = " + num(pt.x) + " is outside the universe [" + num(v.min) + ", " + num(v.max) + "]");
    else if (k > 0 && pt.x < t.points[k - 1].x)
      bad("x must not decrease (" + num(pt.x) + " after " + num(t.points[k - 1].x) + ")");
    else if (k > 1 && pt.x == t.points[k - 1].x && pt.x == t.points[k - 2].x)
      bad("at most two points may share x = " + num(pt.x) + " (a vertical step)");
    if (!std::isfinite(pt.mu)) bad("mu must be a finite number");
    else if (pt.mu < 0 || pt.mu > 1) bad("mu must be within [0, 1], got " + num(pt.mu));
  }
  return points_ok;
}

void check_variable(const Variable& v, const std::string& vpath, bool output, Issues& issues) {
  check_name(v.name, join(vpath, "name"), issues);
  if (!std::isfinite(v.min)) issues.error(join(vpath, "min"), "must be a finite number");
  if (!std::isfinite(v.max)) issues.error(join(vpath, "max"), "must be a finite number");
  if (v.max <= v.min)
    issues.error(join(vpath, "max"), "must be greater than min (" + num(v.min) + "), got " + num(v.max));
  const std::string tpath = join(vpath, "terms");
  if (v.terms.empty()) issues.error(tpath, "must list at least one term");
  if (v.terms.size() > kMaxTerms)
    issues.error(tpath, "at most " + std::to_string(kMaxTerms) + " terms per variable");
  for (std::size_t j = 0; j < v.terms.size(); ++j) {
    const Term& t = v.terms[j];
    const std::string p = index(tpath, j);
    check_name(t.name, join(p, "name"), issues);
    for (std::size_t k = 0; k < j; ++k)
      if (v.terms[k].name == t.name)
        issues.error(join(p, "name"), "duplicate term name '" + t.name + "' (also terms[" +
                                          std::to_string(k) + "])");
    const bool points_ok = check_points(t, v, join(p, "points"), issues);
    if (output && points_ok && v.max > v.min && term_area(t, v.min, v.max) <= 0)
      issues.error(p, "is 0 over the whole universe, so a rule choosing it has no centroid");
  }
}

void check_side(const std::vector<Variable>& vars, const std::string& vpath, bool output,
                Issues& issues) {
  if (vars.empty()) issues.error(vpath, std::string("must list at least one ") + (output ? "output" : "input"));
  if (vars.size() > kMaxVariables)
    issues.error(vpath, "at most " + std::to_string(kMaxVariables) + " variables");
  for (std::size_t i = 0; i < vars.size(); ++i) check_variable(vars[i], index(vpath, i), output, issues);
}

bool is_degree(const Rule::Op& o) {
  return o.kind == Rule::OpKind::degree || o.kind == Rule::OpKind::negated_degree;
}

bool mentions(const Rule& r, bool output, std::size_t variable, std::size_t term) {
  if (output)
    return std::any_of(r.consequents.begin(), r.consequents.end(),
                       [&](const auto& c) { return c.output == variable && c.term == term; });
  return std::any_of(r.antecedent.begin(), r.antecedent.end(), [&](const Rule::Op& o) {
    return is_degree(o) && o.input == variable && o.term == term;
  });
}

}  // namespace

void check_variables(const Definition& def, const std::string& path, Issues& issues) {
  check_side(def.inputs, join(path, "inputs"), false, issues);
  check_side(def.outputs, join(path, "outputs"), true, issues);
  std::vector<std::pair<std::string, std::string>> seen;  // name, path
  auto note = [&](const std::vector<Variable>& vars, const char* side) {
    for (std::size_t i = 0; i < vars.size(); ++i) {
      const std::string p = join(index(join(path, side), i), "name");
      for (const auto& [n, other] : seen)
        if (n == vars[i].name) issues.error(p, "duplicate variable name '" + n + "' (also " + other + ")");
      seen.emplace_back(vars[i].name, p);
    }
  };
  note(def.inputs, "inputs");
  note(def.outputs, "outputs");
}

std::vector<Rule> compile_rules(const Definition& def, const std::string& path, Issues& issues) {
  std::vector<Rule> rules;
  const std::string rpath = join(path, "rules");
  if (def.rules.empty()) issues.error(rpath, "must contain at least one rule");
  if (def.rules.size() > kMaxRules)
    issues.error(rpath, "at most " + std::to_string(kMaxRules) + " rules");
  for (std::size_t r = 0; r < def.rules.size(); ++r) {
    auto parsed = parse_rule(def.rules[r], def.inputs, def.outputs);
    if (auto* e = std::get_if<RuleError>(&parsed)) {
      issues.error(index(rpath, r), "column " + std::to_string(e->column) + ": " + e->message);
      continue;
    }
    Rule rule = std::get<Rule>(std::move(parsed));
    const auto props = std::count_if(rule.antecedent.begin(), rule.antecedent.end(), is_degree);
    if (static_cast<std::size_t>(props) > kMaxPropositions)
      issues.error(index(rpath, r), "at most " + std::to_string(kMaxPropositions) + " propositions per rule");
    rules.push_back(std::move(rule));
  }
  return rules;
}

void warn_unused_terms(const Definition& def, const std::vector<Rule>& rules, const std::string& path,
                       Issues& issues) {
  auto warn = [&](const std::vector<Variable>& vars, const char* side, bool output) {
    for (std::size_t i = 0; i < vars.size(); ++i)
      for (std::size_t j = 0; j < vars[i].terms.size(); ++j)
        if (std::none_of(rules.begin(), rules.end(), [&](const Rule& r) { return mentions(r, output, i, j); }))
          issues.warning(index(join(index(join(path, side), i), "terms"), j), "not used by any rule");
  };
  warn(def.inputs, "inputs", false);
  warn(def.outputs, "outputs", true);
}

}  // namespace hydro::fis::detail
