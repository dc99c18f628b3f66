#include "rule_parser.hpp"

#include <algorithm>
#include <cctype>
#include <optional>

namespace hydro::fis::detail {
namespace {

enum class Tok { ident, lparen, rparen, end, bad };

struct Token {
  Tok kind;
  std::string text;
  std::size_t column;
};

std::string upper(std::string_view s) {
  std::string out(s);
  for (auto& c : out) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

bool ident_start(char c) { return std::isalpha(static_cast<unsigned char>(c)) || c == '_'; }
bool ident_char(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }

std::vector<Token> tokenize(std::string_view s) {
  std::vector<Token> out;
  std::size_t i = 0;
  while (i < s.size()) {
    const char c = s[i];
    if (std::isspace(static_cast<unsigned char>(c))) {
      ++i;
    } else if (c == '(' || c == ')') {
      out.push_back({c == '(' ? Tok::lparen : Tok::rparen, std::string(1, c), i + 1});
      ++i;
    } else if (ident_start(c)) {
      const std::size_t start = i;
      while (i < s.size() && ident_char(s[i])) ++i;
      out.push_back({Tok::ident, std::string(s.substr(start, i - start)), start + 1});
    } else {
      out.push_back({Tok::bad, std::string(1, c), i + 1});
      return out;
    }
  }
  out.push_back({Tok::end, "", s.size() + 1});
  return out;
}

std::string names(const std::vector<Variable>& vars) {
  std::string out;
  for (const auto& v : vars) out += (out.empty() ? "" : ", ") + v.name;
  return out;
}
std::string term_names(const Variable& v) {
  std::string out;
  for (const auto& t : v.terms) out += (out.empty() ? "" : ", ") + t.name;
  return out;
}

class Parser {
 public:
  Parser(std::string_view text, const std::vector<Variable>& inputs,
         const std::vector<Variable>& outputs)
      : toks_(tokenize(text)), inputs_(inputs), outputs_(outputs) {}

  std::variant<Rule, RuleError> run() {
    if (toks_.back().kind == Tok::bad)
      return RuleError{toks_.back().column, "unexpected character '" + toks_.back().text + "'"};
    if (!keyword("IF")) return fail("a rule starts with IF");
    if (!expr()) return *error_;
    if (!keyword("THEN")) return fail("expected AND, OR or THEN");
    do {
      if (!consequent()) return *error_;
    } while (keyword("AND"));
    if (peek().kind != Tok::end) return fail("expected AND or the end of the rule");
    return std::move(rule_);
  }

 private:
  const Token& peek() const { return toks_[pos_]; }
  bool is_kw(const Token& t, std::string_view kw) const {
    return t.kind == Tok::ident && upper(t.text) == kw;
  }
  bool keyword(std::string_view kw) {
    if (!is_kw(peek(), kw)) return false;
    ++pos_;
    return true;
  }
  RuleError fail(std::string message) {
    const Token& t = peek();
    std::string found = t.kind == Tok::end ? "the end of the rule" : "'" + t.text + "'";
    error_ = RuleError{t.column, std::move(message) + ", found " + found};
    return *error_;
  }
  RuleError fail_at(const Token& t, std::string message) {
    error_ = RuleError{t.column, std::move(message)};
    return *error_;
  }
  void emit(Rule::OpKind k, std::size_t input = 0, std::size_t term = 0) {
    rule_.antecedent.push_back(
        {k, static_cast<std::uint16_t>(input), static_cast<std::uint16_t>(term)});
  }

  bool expr() {
    if (!conj()) return false;
    while (keyword("OR")) {
      if (!conj()) return false;
      emit(Rule::OpKind::op_or);
    }
    return true;
  }
  bool conj() {
    if (!unary()) return false;
    // AND after the antecedent belongs to it unless THEN came first; here we
    // are still before THEN, so every AND is a conjunction.
    while (keyword("AND")) {
      if (!unary()) return false;
      emit(Rule::OpKind::op_and);
    }
    return true;
  }
  // The parser recurses once per '(' and NOT. A rule is at most a few dozen
  // propositions, so anything deeper is a hostile or broken file and must be
  // an error, not a stack overflow (a 100 KB rule of '(' crashed hydrod).
  static constexpr int kMaxNesting = 32;
  struct Nest {
    int& depth;
    explicit Nest(int& d) : depth(++d) {}
    ~Nest() { --depth; }
    Nest(const Nest&) = delete;
    Nest& operator=(const Nest&) = delete;
  };
  bool too_deep() {
    if (depth_ <= kMaxNesting) return false;
    fail("nested deeper than " + std::to_string(kMaxNesting) + " levels of '(' and NOT");
    return true;
  }
  bool unary() {
    if (is_kw(peek(), "NOT")) {
      const Nest nest(depth_);
      if (too_deep()) return false;
      ++pos_;
      if (!unary()) return false;
      emit(Rule::OpKind::op_not);
      return true;
    }
    if (peek().kind == Tok::lparen) {
      const Nest nest(depth_);
      if (too_deep()) return false;
      ++pos_;
      if (!expr()) return false;
      if (peek().kind != Tok::rparen) {
        fail("expected AND, OR or ')'");
        return false;
      }
      ++pos_;
      return true;
    }
    return proposition();
  }
  // Reads "<var> IS <term>" and returns the indices, or nullopt with error_ set.
  std::optional<std::pair<std::size_t, std::size_t>> var_is_term(
      const std::vector<Variable>& vars, const std::vector<Variable>& wrong_side,
      const char* side, bool allow_not, bool& negated) {
    const Token& v = peek();
    if (v.kind != Tok::ident || is_keyword(v.text)) {
      fail(std::string("expected ") + (std::string(side) == "input" ? "an input" : "an output") +
           " variable");
      return std::nullopt;
    }
    auto vi = std::find_if(vars.begin(), vars.end(), [&](const auto& x) { return x.name == v.text; });
    if (vi == vars.end()) {
      const bool other = std::any_of(wrong_side.begin(), wrong_side.end(),
                                     [&](const auto& x) { return x.name == v.text; });
      fail_at(v, other ? "'" + v.text + "' is not an " + side + " variable here"
                       : "unknown " + std::string(side) + " variable '" + v.text + "' (" + side +
                             "s: " + names(vars) + ")");
      return std::nullopt;
    }
    ++pos_;
    if (!keyword("IS")) {
      fail("expected IS after '" + v.text + "'");
      return std::nullopt;
    }
    negated = allow_not && keyword("NOT");
    const Token& t = peek();
    if (t.kind != Tok::ident || is_keyword(t.text)) {
      fail("expected a term of " + v.text);
      return std::nullopt;
    }
    auto ti = vi->term_index(t.text);
    if (!ti) {
      fail_at(t, "unknown term '" + t.text + "' of " + v.text + " (terms: " + term_names(*vi) + ")");
      return std::nullopt;
    }
    ++pos_;
    return std::pair{static_cast<std::size_t>(vi - vars.begin()), *ti};
  }
  bool proposition() {
    bool negated = false;
    auto p = var_is_term(inputs_, outputs_, "input", true, negated);
    if (!p) return false;
    emit(negated ? Rule::OpKind::negated_degree : Rule::OpKind::degree, p->first, p->second);
    return true;
  }
  bool consequent() {
    const Token& start = peek();
    bool negated = false;
    auto p = var_is_term(outputs_, inputs_, "output", false, negated);
    if (!p) return false;
    for (const auto& c : rule_.consequents) {
      if (c.output == p->first) {
        fail_at(start, "output '" + start.text + "' is set twice in this rule");
        return false;
      }
    }
    rule_.consequents.push_back(
        {static_cast<std::uint16_t>(p->first), static_cast<std::uint16_t>(p->second)});
    return true;
  }

  std::vector<Token> toks_;
  std::size_t pos_ = 0;
  int depth_ = 0;
  const std::vector<Variable>& inputs_;
  const std::vector<Variable>& outputs_;
  Rule rule_;
  std::optional<RuleError> error_;
};

}  // namespace

bool is_keyword(std::string_view word) {
  const std::string u = upper(word);
  return u == "IF" || u == "THEN" || u == "AND" || u == "OR" || u == "NOT" || u == "IS";
}

std::variant<Rule, RuleError> parse_rule(std::string_view text, const std::vector<Variable>& inputs,
                                         const std::vector<Variable>& outputs) {
  return Parser(text, inputs, outputs).run();
}

std::string format_rule(const Rule& rule, const std::vector<Variable>& inputs,
                        const std::vector<Variable>& outputs) {
  // Rebuild infix from postfix; precedence 3 = atom/NOT, 2 = AND, 1 = OR.
  struct Part {
    std::string text;
    int prec;
  };
  std::vector<Part> stack;
  auto wrap = [](const Part& p, int min_prec) {
    return p.prec < min_prec ? "(" + p.text + ")" : p.text;
  };
  for (const auto& op : rule.antecedent) {
    using K = Rule::OpKind;
    switch (op.kind) {
      case K::degree:
      case K::negated_degree: {
        const auto& v = inputs[op.input];
        stack.push_back({v.name + (op.kind == K::degree ? " IS " : " IS NOT ") +
                             v.terms[op.term].name,
                         3});
        break;
      }
      case K::op_not: {
        Part a = std::move(stack.back());
        stack.back() = {"NOT " + wrap(a, 3), 3};
        break;
      }
      case K::op_and:
      case K::op_or: {
        const int prec = op.kind == K::op_and ? 2 : 1;
        Part b = std::move(stack.back());
        stack.pop_back();
        Part a = std::move(stack.back());
        stack.back() = {wrap(a, prec) + (prec == 2 ? " AND " : " OR ") + wrap(b, prec + 1), prec};
        break;
      }
    }
  }
  std::string out = "IF " + stack.back().text + " THEN ";
  for (std::size_t i = 0; i < rule.consequents.size(); ++i) {
    const auto& c = rule.consequents[i];
    out += (i ? " AND " : "") + outputs[c.output].name + " IS " +
           outputs[c.output].terms[c.term].name;
  }
  return out;
}

}  // namespace hydro::fis::detail
