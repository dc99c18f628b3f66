// Fis::build's compilation: per input and output the piecewise-linear tables
// the hot path reads, and the rules flattened into truth and clip slots
// (the layouts are described in fis.hpp).
#include <algorithm>
#include <limits>

#include "engine.hpp"
#include "hydro/fis/fis.hpp"

namespace hydro::fis {

Fis::InputTable Fis::input_table(const Variable& v, std::size_t offset) {
  InputTable t;
  t.terms = v.terms.size();
  t.offset = offset;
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
  return t;
}

Fis::OutputTable Fis::output_table(const Variable& v, std::size_t offset) {
  OutputTable t;
  t.terms = v.terms.size();
  t.offset = offset;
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
        if (d > 0 && d < w) cross[detail::pair_index(i, k, t.terms)] = a + d;
      }
    t.cross.insert(t.cross.end(), cross.begin(), cross.end());
  }
  return t;
}

void Fis::build_tables(const Definition& def) {
  for (const auto& v : def.inputs) {
    in_.push_back(input_table(v, degree_count_));
    degree_count_ += v.terms.size();
  }
  for (const auto& v : def.outputs) {
    out_.push_back(output_table(v, clip_count_));
    clip_count_ += v.terms.size();
  }
}

void Fis::flatten_rules() {
  auto is_degree = [](const Rule::Op& op) {
    return op.kind == Rule::OpKind::degree || op.kind == Rule::OpKind::negated_degree;
  };
  auto truth_slot = [&](const Rule::Op& op) {
    return static_cast<std::uint16_t>(2 * (in_[op.input].offset + op.term) +
                                      (op.kind == Rule::OpKind::negated_degree ? 1 : 0));
  };
  auto conjunction = [](const Rule& r) {
    return std::none_of(r.antecedent.begin(), r.antecedent.end(), [](const Rule::Op& op) {
      return op.kind == Rule::OpKind::op_or || op.kind == Rule::OpKind::op_not;
    });
  };
  for (const Rule& r : rules_) {
    cons_per_rule_ = std::max(cons_per_rule_, r.consequents.size());
    if (conjunction(r))
      lits_per_rule_ = std::max<std::size_t>(
          lits_per_rule_,
          static_cast<std::size_t>(std::count_if(r.antecedent.begin(), r.antecedent.end(), is_degree)));
  }
  const auto one_slot = static_cast<std::uint16_t>(2 * degree_count_);
  for (const Rule& r : rules_) {
    FlatRule f{static_cast<std::uint32_t>(flat_ops_.size()), 0, conjunction(r)};
    for (const Rule::Op& op : r.antecedent) {
      if (is_degree(op)) flat_ops_.push_back({Rule::OpKind::degree, truth_slot(op)});
      else if (!f.conjunction) flat_ops_.push_back({op.kind, 0});
    }
    if (f.conjunction)
      while (flat_ops_.size() - f.op_begin < lits_per_rule_) flat_ops_.push_back({Rule::OpKind::degree, one_slot});
    f.op_end = static_cast<std::uint32_t>(flat_ops_.size());
    for (std::size_t c = 0; c < cons_per_rule_; ++c)
      flat_cons_.push_back(static_cast<std::uint16_t>(
          c < r.consequents.size() ? out_[r.consequents[c].output].offset + r.consequents[c].term
                                   : clip_count_));
    flat_rules_.push_back(f);
  }
}

}  // namespace hydro::fis
