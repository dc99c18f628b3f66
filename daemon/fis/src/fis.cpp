#include "hydro/fis/fis.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <sstream>
#include <variant>

#include "rule_parser.hpp"

namespace hydro::fis {

using config::Issues;
using config::index;
using config::join;

namespace {

// Antecedent propositions per rule; bounds the evaluation stack.
constexpr std::size_t kMaxPropositions = 32;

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
  else if (detail::is_keyword(name))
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
    const std::string ppath = join(p, "points");
    if (t.points.size() < 2 || t.points.size() > kMaxPoints) {
      issues.error(ppath, "must have 2 to " + std::to_string(kMaxPoints) + " points, has " +
                              std::to_string(t.points.size()));
      continue;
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

// g(x) = max_i min(c_i, y0_i + s_i (x - a)) over the active terms of one interval.
struct Lines {
  std::array<double, kMaxTerms> c, y0, s;
  std::size_t n = 0;
  [[nodiscard]] double at(double d) const {
    double g = 0;
    for (std::size_t i = 0; i < n; ++i) g = std::max(g, std::min(c[i], y0[i] + s[i] * d));
    return g;
  }
};

std::size_t pair_index(std::size_t i, std::size_t k, std::size_t n) {
  return i * n - i * (i + 1) / 2 + (k - i - 1);
}

struct NoSink {
  void operator()(double, double) const {}
};

}  // namespace

// ---- terms ----

double Term::mu(double x) const {
  if (x <= points.front().x) return points.front().mu;
  for (std::size_t i = 1; i < points.size(); ++i) {
    if (points[i].x >= x) {
      const Point& l = points[i - 1];
      const Point& r = points[i];
      return l.mu + (r.mu - l.mu) * (x - l.x) / (r.x - l.x);
    }
  }
  return points.back().mu;
}

double Term::mu_right(double x) const {
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (points[i].x > x) {
      if (i == 0) return points.front().mu;
      const Point& l = points[i - 1];
      const Point& r = points[i];
      return l.mu + (r.mu - l.mu) * (x - l.x) / (r.x - l.x);
    }
  }
  return points.back().mu;
}

std::optional<std::size_t> Variable::term_index(const std::string& term) const {
  for (std::size_t i = 0; i < terms.size(); ++i)
    if (terms[i].name == term) return i;
  return std::nullopt;
}

// ---- build ----

std::optional<Fis> Fis::build(Definition def, const std::string& path, Issues& issues) {
  const std::size_t errors_before = issues.errors().size();
  check_side(def.inputs, join(path, "inputs"), false, issues);
  check_side(def.outputs, join(path, "outputs"), true, issues);
  {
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
  if (issues.errors().size() != errors_before) return std::nullopt;  // rules need sound variables

  Fis fis;
  const std::string rpath = join(path, "rules");
  if (def.rules.empty()) issues.error(rpath, "must contain at least one rule");
  if (def.rules.size() > kMaxRules)
    issues.error(rpath, "at most " + std::to_string(kMaxRules) + " rules");
  for (std::size_t r = 0; r < def.rules.size(); ++r) {
    auto parsed = detail::parse_rule(def.rules[r], def.inputs, def.outputs);
    if (auto* e = std::get_if<detail::RuleError>(&parsed)) {
      issues.error(index(rpath, r), "column " + std::to_string(e->column) + ": " + e->message);
      continue;
    }
    Rule rule = std::get<Rule>(std::move(parsed));
    const auto props = std::count_if(rule.antecedent.begin(), rule.antecedent.end(), [](const Rule::Op& o) {
      return o.kind == Rule::OpKind::degree || o.kind == Rule::OpKind::negated_degree;
    });
    if (static_cast<std::size_t>(props) > kMaxPropositions)
      issues.error(index(rpath, r), "at most " + std::to_string(kMaxPropositions) + " propositions per rule");
    fis.rules_.push_back(std::move(rule));
  }
  if (issues.errors().size() != errors_before) return std::nullopt;

  // A term no rule mentions is harmless but usually a typo elsewhere.
  auto warn_unused = [&](const std::vector<Variable>& vars, const char* side, bool output) {
    for (std::size_t i = 0; i < vars.size(); ++i)
      for (std::size_t j = 0; j < vars[i].terms.size(); ++j) {
        const bool used = std::any_of(fis.rules_.begin(), fis.rules_.end(), [&](const Rule& r) {
          if (output)
            return std::any_of(r.consequents.begin(), r.consequents.end(),
                               [&](const auto& c) { return c.output == i && c.term == j; });
          return std::any_of(r.antecedent.begin(), r.antecedent.end(), [&](const Rule::Op& o) {
            return (o.kind == Rule::OpKind::degree || o.kind == Rule::OpKind::negated_degree) &&
                   o.input == i && o.term == j;
          });
        });
        if (!used)
          issues.warning(index(join(index(join(path, side), i), "terms"), j), "not used by any rule");
      }
  };
  warn_unused(def.inputs, "inputs", false);
  warn_unused(def.outputs, "outputs", true);

  for (const auto& v : def.inputs) {
    InputTable t;
    t.terms = v.terms.size();
    t.offset = fis.degree_count_;
    fis.degree_count_ += t.terms;
    for (const auto& term : v.terms)
      for (const auto& p : term.points) t.bounds.push_back(p.x);
    std::sort(t.bounds.begin(), t.bounds.end());
    t.bounds.erase(std::unique(t.bounds.begin(), t.bounds.end()), t.bounds.end());
    const std::size_t n = t.bounds.size();
    for (std::size_t k = 0; k <= n; ++k) {
      // Outside the breakpoints every term is constant (rise 0, width 1).
      const bool inner = k > 0 && k < n;
      t.x0.push_back(k == 0 ? t.bounds.front() : t.bounds[k - 1]);
      t.x1.push_back(inner ? t.bounds[k] : t.x0.back());
      t.inv_width.push_back(inner ? 1.0 / (t.bounds[k] - t.bounds[k - 1]) : 0.0);
      for (const auto& term : v.terms) {
        const double start = k == 0 ? term.mu(t.bounds.front()) : term.mu_right(t.bounds[k - 1]);
        t.coef.push_back(start);
        t.coef.push_back(inner ? term.mu(t.bounds[k]) - start : 0.0);
      }
    }
    fis.in_.push_back(std::move(t));
  }
  for (const auto& v : def.outputs) {
    OutputTable t;
    t.terms = v.terms.size();
    t.offset = fis.clip_count_;
    fis.clip_count_ += t.terms;
    t.xs = {v.min, v.max};
    for (const auto& term : v.terms)
      for (const auto& p : term.points)
        if (p.x > v.min && p.x < v.max) t.xs.push_back(p.x);
    std::sort(t.xs.begin(), t.xs.end());
    t.xs.erase(std::unique(t.xs.begin(), t.xs.end()), t.xs.end());
    const std::size_t pairs = t.terms * (t.terms - 1) / 2;
    for (std::size_t j = 0; j + 1 < t.xs.size(); ++j) {
      const double a = t.xs[j], w = t.xs[j + 1] - a;
      std::uint32_t mask = 0;
      const std::size_t base = t.y0.size();
      for (std::size_t i = 0; i < t.terms; ++i) {
        const double y0 = v.terms[i].mu_right(a), y1 = v.terms[i].mu(t.xs[j + 1]);
        t.y0.push_back(y0);
        t.slope.push_back((y1 - y0) / w);
        t.inv_slope.push_back(y1 == y0 ? 0.0 : w / (y1 - y0));
        if (y0 > 0 || y1 > 0) mask |= 1u << i;
      }
      t.nonzero.push_back(mask);
      std::vector<double> cross(pairs, std::numeric_limits<double>::quiet_NaN());
      for (std::size_t i = 0; i < t.terms; ++i)
        for (std::size_t k = i + 1; k < t.terms; ++k) {
          const double ds = t.slope[base + i] - t.slope[base + k];
          if (ds == 0) continue;
          const double d = (t.y0[base + k] - t.y0[base + i]) / ds;
          if (d > 0 && d < w) cross[pair_index(i, k, t.terms)] = a + d;
        }
      t.cross.insert(t.cross.end(), cross.begin(), cross.end());
    }
    fis.out_.push_back(std::move(t));
  }
  auto is_degree = [](const Rule::Op& op) {
    return op.kind == Rule::OpKind::degree || op.kind == Rule::OpKind::negated_degree;
  };
  auto truth_slot = [&](const Rule::Op& op) {
    return static_cast<std::uint16_t>(2 * (fis.in_[op.input].offset + op.term) +
                                      (op.kind == Rule::OpKind::negated_degree ? 1 : 0));
  };
  auto conjunction = [](const Rule& r) {
    return std::none_of(r.antecedent.begin(), r.antecedent.end(), [](const Rule::Op& op) {
      return op.kind == Rule::OpKind::op_or || op.kind == Rule::OpKind::op_not;
    });
  };
  for (const Rule& r : fis.rules_) {
    fis.cons_per_rule_ = std::max(fis.cons_per_rule_, r.consequents.size());
    if (conjunction(r))
      fis.lits_per_rule_ = std::max<std::size_t>(
          fis.lits_per_rule_, static_cast<std::size_t>(std::count_if(
                                  r.antecedent.begin(), r.antecedent.end(), is_degree)));
  }
  const auto one_slot = static_cast<std::uint16_t>(2 * fis.degree_count_);
  for (const Rule& r : fis.rules_) {
    FlatRule f{static_cast<std::uint32_t>(fis.flat_ops_.size()), 0, conjunction(r)};
    for (const Rule::Op& op : r.antecedent) {
      if (is_degree(op)) fis.flat_ops_.push_back({Rule::OpKind::degree, truth_slot(op)});
      else if (!f.conjunction) fis.flat_ops_.push_back({op.kind, 0});
    }
    if (f.conjunction)
      while (fis.flat_ops_.size() - f.op_begin < fis.lits_per_rule_)
        fis.flat_ops_.push_back({Rule::OpKind::degree, one_slot});
    f.op_end = static_cast<std::uint32_t>(fis.flat_ops_.size());
    for (std::size_t c = 0; c < fis.cons_per_rule_; ++c)
      fis.flat_cons_.push_back(static_cast<std::uint16_t>(
          c < r.consequents.size()
              ? fis.out_[r.consequents[c].output].offset + r.consequents[c].term
              : fis.clip_count_));
    fis.flat_rules_.push_back(f);
  }
  if (std::all_of(fis.flat_rules_.begin(), fis.flat_rules_.end(), [](const FlatRule& f) { return f.conjunction; })) {
    static constexpr std::array<std::array<FireFn, 3>, 3> fixed{{
        {&Fis::fire_fixed<1, 1>, &Fis::fire_fixed<1, 2>, &Fis::fire_fixed<1, 3>},
        {&Fis::fire_fixed<2, 1>, &Fis::fire_fixed<2, 2>, &Fis::fire_fixed<2, 3>},
        {&Fis::fire_fixed<3, 1>, &Fis::fire_fixed<3, 2>, &Fis::fire_fixed<3, 3>}}};
    if (fis.lits_per_rule_ >= 1 && fis.lits_per_rule_ <= 3 && fis.cons_per_rule_ <= 3)
      fis.fire_fast_ = fixed[fis.lits_per_rule_ - 1][fis.cons_per_rule_ - 1];
  }
  fis.def_ = std::move(def);
  return fis;
}

// ---- lookups ----

std::string Fis::rule_text(std::size_t rule) const {
  return detail::format_rule(rules_.at(rule), def_.inputs, def_.outputs);
}

std::optional<std::size_t> Fis::input_index(const std::string& name) const {
  for (std::size_t i = 0; i < def_.inputs.size(); ++i)
    if (def_.inputs[i].name == name) return i;
  return std::nullopt;
}
std::optional<std::size_t> Fis::output_index(const std::string& name) const {
  for (std::size_t i = 0; i < def_.outputs.size(); ++i)
    if (def_.outputs[i].name == name) return i;
  return std::nullopt;
}

// ---- inference ----

void Fis::fuzzify(std::span<const double> inputs, double* truth) const {
  for (std::size_t v = 0; v < in_.size(); ++v) {
    const InputTable& t = in_[v];
    const double x = inputs[v];
    // Branch-free interval search: random readings would defeat the predictor.
    std::size_t k = 0;
    for (const double bound : t.bounds) k += bound < x ? 1 : 0;
    const double* c = t.coef.data() + k * t.terms * 2;
    // A multiplication instead of a division; the select keeps t exact at x1.
    const double u = x == t.x1[k] ? 1.0 : (x - t.x0[k]) * t.inv_width[k];
    double* out = truth + 2 * t.offset;
    for (std::size_t i = 0; i < t.terms; ++i) {
      const double d = c[2 * i] + c[2 * i + 1] * u;
      out[2 * i] = d;
      out[2 * i + 1] = 1.0 - d;
    }
  }
  truth[2 * degree_count_] = 1.0;
}

inline double Fis::strength(const FlatRule& r, const double* truth) const {
  const FlatOp* op = flat_ops_.data() + r.op_begin;
  if (r.conjunction) {
    double w = 1;
    for (std::size_t i = 0; i < lits_per_rule_; ++i) w = std::min(w, truth[op[i].slot]);
    return w;
  }
  const FlatOp* end = flat_ops_.data() + r.op_end;
  std::array<double, kMaxPropositions> stack;
  std::size_t top = 0;
  for (; op != end; ++op) {
    switch (op->kind) {
      case Rule::OpKind::degree:
      case Rule::OpKind::negated_degree:  // folded into the slot
        stack[top++] = truth[op->slot];
        break;
      case Rule::OpKind::op_not:
        stack[top - 1] = 1.0 - stack[top - 1];
        break;
      case Rule::OpKind::op_and:
        --top;
        stack[top - 1] = std::min(stack[top - 1], stack[top]);
        break;
      case Rule::OpKind::op_or:
        --top;
        stack[top - 1] = std::max(stack[top - 1], stack[top]);
        break;
    }
  }
  return stack[0];
}

void Fis::fire(const double* truth, double* clip, double* rule_strengths) const {
  const std::uint16_t* cons = flat_cons_.data();
  for (std::size_t i = 0; i < flat_rules_.size(); ++i, cons += cons_per_rule_) {
    const double w = strength(flat_rules_[i], truth);
    if (rule_strengths != nullptr) rule_strengths[i] = w;
    // No "w > 0" test: max with 0 is harmless and cheaper than a mispredicted branch.
    for (std::size_t c = 0; c < cons_per_rule_; ++c) {
      const double cur = clip[cons[c]];
      clip[cons[c]] = cur < w ? w : cur;
    }
  }
}

template <std::size_t L, std::size_t M>
void Fis::fire_fixed(const double* truth, double* clip, double*) const {
  const FlatOp* op = flat_ops_.data();
  const std::uint16_t* cons = flat_cons_.data();
  for (std::size_t i = 0; i < flat_rules_.size(); ++i, op += L, cons += M) {
    double w = truth[op[0].slot];
    for (std::size_t l = 1; l < L; ++l) w = std::min(w, truth[op[l].slot]);
    for (std::size_t c = 0; c < M; ++c) {
      const double cur = clip[cons[c]];
      clip[cons[c]] = cur < w ? w : cur;
    }
  }
}

template <class Sink>
double Fis::centroid(const OutputTable& t, const double* clip, double& area_out, Sink&& sink) {
  std::uint32_t active = 0;
  for (std::size_t i = 0; i < t.terms; ++i)
    if (clip[i] > 0) active |= 1u << i;
  area_out = 0;
  if (active == 0) return 0;
  double area = 0, moment = 0;
  // Candidate split points of one interval: its ends, every line meeting every
  // clip level, every pair of lines crossing. Between two consecutive
  // candidates each clipped term is one line and no two of them cross, so
  // the aggregate is linear there and trapezoids are exact.
  std::array<double, kMaxTerms * kMaxTerms + kMaxTerms * (kMaxTerms - 1) / 2 + 2> pts;
  std::array<std::uint8_t, kMaxTerms> idx;
  for (std::size_t j = 0; j + 1 < t.xs.size(); ++j) {
    const double a = t.xs[j], b = t.xs[j + 1];
    std::uint32_t m = active & t.nonzero[j];
    if (m == 0) {
      sink(a, 0.0);
      sink(b, 0.0);
      continue;
    }
    Lines g;
    const std::size_t row = j * t.terms;
    while (m) {
      const auto i = static_cast<std::size_t>(std::countr_zero(m));
      m &= m - 1;
      idx[g.n] = static_cast<std::uint8_t>(i);
      g.c[g.n] = clip[i];
      g.y0[g.n] = t.y0[row + i];
      g.s[g.n] = t.slope[row + i];
      ++g.n;
    }
    std::size_t np = 0;
    pts[np++] = a;
    for (std::size_t i = 0; i < g.n; ++i) {
      const double inv = t.inv_slope[row + idx[i]];
      if (inv == 0) continue;
      for (std::size_t k = 0; k < g.n; ++k) {
        if (k != i && g.c[k] > g.c[i]) continue;  // line i is clipped below c_k: no meeting
        const double x = a + (g.c[k] - g.y0[i]) * inv;
        if (x > a && x < b) pts[np++] = x;
      }
    }
    if (g.n > 1) {
      const double* cross = t.cross.data() + j * (t.terms * (t.terms - 1) / 2);
      for (std::size_t i = 0; i < g.n; ++i)
        for (std::size_t k = i + 1; k < g.n; ++k) {
          const double x = cross[pair_index(idx[i], idx[k], t.terms)];
          if (!std::isnan(x)) pts[np++] = x;
        }
    }
    // Rank sort of the inner candidates: a handful of values, and comparisons
    // without branches beat any sort that mispredicts on random readings.
    std::array<double, pts.size()> sorted;
    sorted[0] = a;
    for (std::size_t p = 1; p < np; ++p) {
      std::size_t rank = 1;
      for (std::size_t q = 1; q < np; ++q)
        rank += static_cast<std::size_t>((pts[q] < pts[p]) | ((pts[q] == pts[p]) & (q < p)));
      sorted[rank] = pts[p];
    }
    sorted[np++] = b;
    double xl = a, gl = g.at(0);
    sink(a, gl);
    for (std::size_t p = 1; p < np; ++p) {
      const double xr = sorted[p];  // equal neighbours add an empty trapezoid
      const double gr = g.at(xr - a);
      const double h = xr - xl;
      area += h * (gl + gr);
      moment += h * (gl * (2 * xl + xr) + gr * (xl + 2 * xr));
      sink(xr, gr);
      xl = xr;
      gl = gr;
    }
  }
  // area and moment were summed without their constant factors 1/2 and 1/6.
  area_out = area * 0.5;
  return area > 0 ? moment / (3 * area) : 0;
}

void Fis::infer(std::span<const double> inputs, std::span<double> outputs,
                std::span<bool> fired) const {
  std::array<double, 2 * kMaxVariables * kMaxTerms + 1> truth;
  std::array<double, kMaxVariables * kMaxTerms + 1> clip;
  std::fill_n(clip.begin(), clip_count_, 0.0);
  const bool finite = std::all_of(inputs.begin(), inputs.end(), [](double x) { return std::isfinite(x); });
  if (finite) {
    fuzzify(inputs, truth.data());
    (this->*fire_fast_)(truth.data(), clip.data(), nullptr);
  }
  for (std::size_t o = 0; o < out_.size(); ++o) {
    double area = 0;
    outputs[o] = centroid(out_[o], clip.data() + out_[o].offset, area, NoSink{});
    fired[o] = area > 0;
  }
}

Explanation Fis::explain(std::span<const double> inputs) const {
  Explanation e;
  std::vector<double> truth(2 * degree_count_ + 1, 0.0);
  const bool finite = std::all_of(inputs.begin(), inputs.end(), [](double x) { return std::isfinite(x); });
  if (finite) fuzzify(inputs, truth.data());
  for (const auto& t : in_) {
    auto& d = e.degrees.emplace_back();
    for (std::size_t i = 0; i < t.terms; ++i) d.push_back(truth[2 * (t.offset + i)]);
  }
  std::vector<double> clip(clip_count_ + 1, 0.0);
  e.rule_strengths.assign(rules_.size(), 0.0);
  if (finite) fire(truth.data(), clip.data(), e.rule_strengths.data());
  for (const auto& t : out_) {
    Explanation::OutputDetail d;
    d.clip.assign(clip.begin() + static_cast<std::ptrdiff_t>(t.offset),
                  clip.begin() + static_cast<std::ptrdiff_t>(t.offset + t.terms));
    std::vector<Point> pts;
    d.centroid = centroid(t, d.clip.data(), d.area, [&pts](double x, double y) {
      if (!pts.empty() && pts.back().x == x && pts.back().mu == y) return;
      // Drop the middle of three collinear points: only real breakpoints remain.
      if (pts.size() >= 2) {
        const Point& p0 = pts[pts.size() - 2];
        const Point& p1 = pts.back();
        const double cross = (p1.x - p0.x) * (y - p0.mu) - (p1.mu - p0.mu) * (x - p0.x);
        if (p1.x > p0.x && x > p1.x && std::abs(cross) <= 1e-12 * (x - p0.x)) pts.pop_back();
      }
      pts.push_back({x, y});
    });
    d.fired = d.area > 0;
    d.aggregate = std::move(pts);
    e.outputs.push_back(std::move(d));
  }
  return e;
}

// ---- dosing ----

std::optional<DosingFis> DosingFis::from(Fis fis, const std::string& path, Issues& issues) {
  const std::size_t errors_before = issues.errors().size();
  auto require = [&](const std::vector<Variable>& vars, const char* side,
                     std::initializer_list<const char*> wanted) {
    const std::string p = join(path, side);
    std::string list;
    for (const char* w : wanted) list += (list.empty() ? "" : ", ") + std::string(w);
    for (const char* w : wanted)
      if (std::none_of(vars.begin(), vars.end(), [&](const Variable& v) { return v.name == w; }))
        issues.error(p, std::string("needs a variable named '") + w + "' (hydrod uses " + list + ")");
    for (std::size_t i = 0; i < vars.size(); ++i)
      if (std::none_of(wanted.begin(), wanted.end(), [&](const char* w) { return vars[i].name == w; }))
        issues.error(join(index(p, i), "name"),
                     "'" + vars[i].name + "' is not one hydrod knows (" + list + ")");
  };
  require(fis.inputs(), "inputs", {"ph", "tds"});
  require(fis.outputs(), "outputs", {"ph_up", "ph_down", "ab_mix"});
  if (issues.errors().size() != errors_before) return std::nullopt;
  DosingFis d(std::move(fis));
  d.ph_ = *d.fis_.input_index("ph");
  d.tds_ = *d.fis_.input_index("tds");
  d.up_ = *d.fis_.output_index("ph_up");
  d.down_ = *d.fis_.output_index("ph_down");
  d.ab_ = *d.fis_.output_index("ab_mix");
  return d;
}

std::array<double, 2> DosingFis::inputs(double ph, double tds_ppm) const {
  std::array<double, 2> in{};
  in[ph_] = ph;
  in[tds_] = tds_ppm;
  return in;
}

Dose DosingFis::operator()(double ph, double tds_ppm) const {
  const auto in = inputs(ph, tds_ppm);
  std::array<double, 3> out{};
  std::array<bool, 3> fired{};
  fis_.infer(in, out, fired);
  return {out[up_], out[down_], out[ab_], fired[up_], fired[down_], fired[ab_]};
}

}  // namespace hydro::fis
