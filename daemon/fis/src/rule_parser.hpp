#pragma once
// Rule text <-> compiled Rule. Grammar (keywords case-insensitive, NOT binds
// tightest, then AND, then OR):
//   rule       := IF expr THEN consequent { AND consequent }
//   expr       := conj { OR conj }
//   conj       := unary { AND unary }
//   unary      := NOT unary | "(" expr ")" | input IS [NOT] term
//   consequent := output IS term
#include <cstddef>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "hydro/fis/fis.hpp"

namespace hydro::fis::detail {

struct RuleError {
  std::size_t column;  // 1-based
  std::string message;
};

std::variant<Rule, RuleError> parse_rule(std::string_view text, const std::vector<Variable>& inputs,
                                         const std::vector<Variable>& outputs);
std::string format_rule(const Rule& rule, const std::vector<Variable>& inputs,
                        const std::vector<Variable>& outputs);
bool is_keyword(std::string_view word);

}  // namespace hydro::fis::detail
