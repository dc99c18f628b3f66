#include "hydro/fis/fis.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <sstream>
#include <variant>

#include "check.hpp"
#include "rule_parser.hpp"

namespace hydro::fis {

using config::Issues;
using config::index;
using config::join;

namespace {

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
  auto failed = [&] { return issues.errors().size() != errors_before; };
  detail::check_variables(def, path, issues);
  if (failed()) return std::nullopt;  // rules need sound variables
  Fis fis;
  fis.rules_ = detail::compile_rules(def, path, issues);
  if (failed()) return std::nullopt;
  detail::warn_unused_terms(def, fis.rules_, path, issues);
  fis.build_tables(def);
  fis.flatten_rules();
  fis.choose_fire_fast();
  fis.def_ = std::move(def);
  return fis;
}

void Fis::choose_fire_fast() {
  if (!std::all_of(flat_rules_.begin(), flat_rules_.end(), [](const FlatRule& f) { return f.conjunction; }))
    return;
  static constexpr std::array<std::array<FireFn, 3>, 3> fixed{{
      {&Fis::fire_fixed<1, 1>, &Fis::fire_fixed<1, 2>, &Fis::fire_fixed<1, 3>},
      {&Fis::fire_fixed<2, 1>, &Fis::fire_fixed<2, 2>, &Fis::fire_fixed<2, 3>},
      {&Fis::fire_fixed<3, 1>, &Fis::fire_fixed<3, 2>, &Fis::fire_fixed<3, 3>}}};
  if (lits_per_rule_ >= 1 && lits_per_rule_ <= 3 && cons_per_rule_ <= 3)
    fire_fast_ = fixed[lits_per_rule_ - 1][cons_per_rule_ - 1];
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
  std::array<double, detail::kMaxPropositions> stack;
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
          const double x = cross[detail::pair_index(idx[i], idx[k], t.terms)];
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
  for (std::size_t o : {up_, down_, ab_})
    if (!(out[o] > kOffMs)) out[o] = 0, fired[o] = false;
  return {out[up_], out[down_], out[ab_], fired[up_], fired[down_], fired[ab_]};
}

}  // namespace hydro::fis
