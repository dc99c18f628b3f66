#pragma once
// What the compiled tables (tables.cpp) and the inference (fis.cpp) share.
#include <cstddef>

namespace hydro::fis::detail {

// Antecedent propositions per rule; bounds the evaluation stack.
inline constexpr std::size_t kMaxPropositions = 32;

// Index of the term pair (i, k), i < k < n, in an interval's crossing list.
inline std::size_t pair_index(std::size_t i, std::size_t k, std::size_t n) {
  return i * n - i * (i + 1) / 2 + (k - i - 1);
}

}  // namespace hydro::fis::detail
