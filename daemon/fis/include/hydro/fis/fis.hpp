#pragma once
// Mamdani fuzzy inference (AND = min, OR = max, NOT = 1 - mu, implication =
// min, aggregation = max) with an exact centroid: the aggregate is piecewise
// linear, so its area and first moment are integrated in closed form between
// its breakpoints (term breakpoints, clip points and crossings, all found
// analytically). No sampling resolution, no I/O, no allocation per inference.
//
// Membership functions are point lists [[x, mu], ...] with x non-decreasing.
// Step convention (docs/fis.md): mu is left-continuous. At a vertical step, two
// points with the same x, the FIRST point owns x and the second gives the
// value just above it; (625,0)(1050,1)(1400,1)(1400,0) is 1 at 1400 and 0
// above. Left of the first point and right of the last one, mu stays at that
// point's value.
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "hydro/common/config_reader.hpp"

namespace hydro::fis {

// Limits keep every per-inference scratch array fixed-size on the stack.
inline constexpr std::size_t kMaxVariables = 8;       // per side (inputs, outputs)
inline constexpr std::size_t kMaxTerms = 16;          // per variable
inline constexpr std::size_t kMaxPoints = 64;         // per term
inline constexpr std::size_t kMaxRules = 256;

struct Point {
  double x = 0;
  double mu = 0;
  friend bool operator==(const Point&, const Point&) = default;
};

struct Term {
  std::string name;
  std::vector<Point> points;
  // Membership with the step convention above (reference evaluation; the
  // engine uses precomputed tables that agree with it).
  [[nodiscard]] double mu(double x) const;
  // The value just above x (differs from mu(x) only at a step).
  [[nodiscard]] double mu_right(double x) const;
};

struct Variable {
  std::string name;
  std::string unit;   // for people: "pH", "ppm", "ms"
  std::string label;  // for plots; defaults to name
  double min = 0;
  double max = 1;
  std::vector<Term> terms;
  [[nodiscard]] std::optional<std::size_t> term_index(const std::string& term) const;
};

// The FIS as configured, before validation.
struct Definition {
  std::vector<Variable> inputs;
  std::vector<Variable> outputs;
  std::vector<std::string> rules;
};

// Compiled rule: antecedent in postfix form, consequents as (output, term).
struct Rule {
  enum class OpKind : std::uint8_t { degree, negated_degree, op_and, op_or, op_not };
  struct Op {
    OpKind kind;
    std::uint16_t input;  // for degree ops
    std::uint16_t term;
  };
  struct Consequent {
    std::uint16_t output;
    std::uint16_t term;
  };
  std::vector<Op> antecedent;
  std::vector<Consequent> consequents;
};

// What the engine did, for people (hydroctl fis eval --explain).
struct Explanation {
  struct OutputDetail {
    std::vector<double> clip;        // per term: max strength of the rules choosing it
    std::vector<Point> aggregate;    // breakpoints of the aggregate over the universe
    double area = 0;
    double centroid = 0;             // the output value (0 when no rule fired)
    bool fired = false;
  };
  std::vector<std::vector<double>> degrees;  // [input][term]
  std::vector<double> rule_strengths;
  std::vector<OutputDetail> outputs;
};

class Fis {
 public:
  // Validates and compiles; nullopt (with every problem in `issues`, paths
  // under `path`) if anything is wrong.
  static std::optional<Fis> build(Definition def, const std::string& path, config::Issues& issues);

  [[nodiscard]] const Definition& definition() const { return def_; }
  [[nodiscard]] const std::vector<Variable>& inputs() const { return def_.inputs; }
  [[nodiscard]] const std::vector<Variable>& outputs() const { return def_.outputs; }
  [[nodiscard]] const std::vector<Rule>& rules() const { return rules_; }
  // The rule in canonical form: keywords upper case, parentheses only where needed.
  [[nodiscard]] std::string rule_text(std::size_t rule) const;
  [[nodiscard]] std::optional<std::size_t> input_index(const std::string& name) const;
  [[nodiscard]] std::optional<std::size_t> output_index(const std::string& name) const;

  // The hot path. inputs.size() == inputs().size(), outputs/fired sized to
  // outputs(). An output no rule fires for is 0 with fired = false. A
  // non-finite input fires nothing, so every output is 0 (nothing is dosed).
  void infer(std::span<const double> inputs, std::span<double> outputs,
             std::span<bool> fired) const;
  [[nodiscard]] Explanation explain(std::span<const double> inputs) const;

 private:
  // Per input: the union of all its terms' breakpoints splits the line into
  // intervals on which every term is linear: mu = start + rise * t with
  // t = (x - x0) / (x1 - x0), forced to exactly 1 at x1, so a term that
  // reaches 0 there gives exactly 0 and no rule fires on rounding dust.
  struct InputTable {
    std::vector<double> bounds;
    std::vector<double> x0, x1, inv_width;  // per interval (bounds.size() + 1 of them)
    std::vector<double> coef;  // [interval][terms][start, rise]
    std::size_t terms = 0;
    std::size_t offset = 0;    // into the flat degree array
  };
  // Per output: same split of [min, max]; per interval and term the line's
  // start value and slope, and the x of every pair of lines' crossing.
  struct OutputTable {
    std::vector<double> xs;      // min = xs[0] < ... < xs.back() = max
    std::vector<double> y0;      // [interval][term] value at the interval start
    std::vector<double> slope;   // [interval][term]
    std::vector<double> inv_slope;  // [interval][term], 0 where the slope is 0
    std::vector<std::uint32_t> nonzero;  // [interval] bit mask of terms not 0 on it
    std::vector<double> cross;   // [interval][pair] line crossing x, NaN if none inside
    std::size_t terms = 0;
    std::size_t offset = 0;      // into the flat clip array
  };
  // Rules flattened for the hot path. Fuzzification writes "truth values":
  // slot 2k = degree of flat term k, 2k+1 = 1 - that, last slot = 1. A
  // conjunction rule is a fixed number of truth slots (padded with the 1),
  // every rule a fixed number of clip slots (padded with a scratch slot), so
  // the loops have constant trip counts and the branch predictor stays quiet.
  struct FlatOp {
    Rule::OpKind kind;     // degree (slot holds the literal, negation included) or an operator
    std::uint16_t slot;
  };
  struct FlatRule {
    std::uint32_t op_begin, op_end;
    bool conjunction;  // ops are exactly lits_per_rule_ truth slots
  };
  // build()'s steps after the checks (tables.cpp, fis.cpp).
  static InputTable input_table(const Variable& v, std::size_t offset);
  static OutputTable output_table(const Variable& v, std::size_t offset);
  void build_tables(const Definition& def);  // in_, out_ and the slot counts
  void flatten_rules();                      // rules_ -> flat_rules_, flat_ops_, flat_cons_
  void choose_fire_fast();                   // fire_fixed<L, M> when every rule fits one
  template <class Sink>
  static double centroid(const OutputTable& t, const double* clip, double& area, Sink&& sink);
  void fuzzify(std::span<const double> inputs, double* truth) const;
  double strength(const FlatRule& r, const double* truth) const;
  // Fills clip from truth values; rule_strengths (if not null) gets every rule's strength.
  void fire(const double* truth, double* clip, double* rule_strengths) const;
  // fire() unrolled for the common shape: all rules are conjunctions of L
  // literals with M consequents (the paper: L = 2, M = 2).
  template <std::size_t L, std::size_t M>
  void fire_fixed(const double* truth, double* clip, double*) const;
  using FireFn = void (Fis::*)(const double*, double*, double*) const;
  FireFn fire_fast_ = &Fis::fire;

  Definition def_;
  std::vector<Rule> rules_;
  std::vector<FlatRule> flat_rules_;
  std::vector<FlatOp> flat_ops_;
  std::vector<std::uint16_t> flat_cons_;  // [rule][cons_per_rule_]
  std::size_t lits_per_rule_ = 0;
  std::size_t cons_per_rule_ = 0;
  std::vector<InputTable> in_;
  std::vector<OutputTable> out_;
  std::size_t degree_count_ = 0;
  std::size_t clip_count_ = 0;
};

// JSON -> Fis. `section` may be null (absent): the shipped default
// (config/hydroctl.json's "fis", compiled in) is used.
std::optional<Fis> parse_fis(const nlohmann::json* section, const std::string& path,
                             config::Issues& issues);
// The "fis" object of config/hydroctl.json as shipped.
const nlohmann::json& default_fis_json();

// What hydrod needs: active times of the three dosing pumps. A pump is off
// (0 ms, not fired) when no rule fired for it or its centroid is at most
// kOffMs: an `off` term centred on 0 (config/hydroctl.json) answers 0 when it
// alone fires, and a pump cannot run for less than a millisecond anyway.
inline constexpr double kOffMs = 0.5;
struct Dose {
  double ph_up_ms = 0;
  double ph_down_ms = 0;
  double ab_mix_ms = 0;
  bool ph_up_fired = false;
  bool ph_down_fired = false;
  bool ab_mix_fired = false;
};

// A Fis whose inputs are exactly ph, tds and outputs exactly ph_up, ph_down,
// ab_mix (any order in the file).
class DosingFis {
 public:
  static std::optional<DosingFis> from(Fis fis, const std::string& path, config::Issues& issues);
  [[nodiscard]] Dose operator()(double ph, double tds_ppm) const;
  [[nodiscard]] const Fis& fis() const { return fis_; }
  [[nodiscard]] std::array<double, 2> inputs(double ph, double tds_ppm) const;
  [[nodiscard]] std::size_t ph_input() const { return ph_; }
  [[nodiscard]] std::size_t tds_input() const { return tds_; }
  [[nodiscard]] std::size_t ph_up_output() const { return up_; }
  [[nodiscard]] std::size_t ph_down_output() const { return down_; }
  [[nodiscard]] std::size_t ab_mix_output() const { return ab_; }

 private:
  explicit DosingFis(Fis fis) : fis_(std::move(fis)) {}
  Fis fis_;
  std::size_t ph_ = 0, tds_ = 0, up_ = 0, down_ = 0, ab_ = 0;
};

// parse_fis + DosingFis::from: the entry point for hydrod's config.
std::optional<DosingFis> parse_dosing_fis(const nlohmann::json* section, const std::string& path,
                                          config::Issues& issues);

}  // namespace hydro::fis
