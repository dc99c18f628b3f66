#pragma once
// The two crash classes of issue 11 that are being fixed in main, so that a
// fuzz run until then can find everything else:
//  1. nlohmann reports a number that overflows a double ("1e999") as
//     json::out_of_range 406, which escapes every `catch (json::parse_error&)`;
//  2. the FIS rule parser recurses once per "(" and per NOT, without a limit.
// With HYDRO_FUZZ_SKIP_KNOWN (CMake option, ON until main has the fixes) the
// harnesses drop exactly these inputs; OFF runs them as the product would.
// docs/fuzzing.md lists the inputs that reproduce them.
#include <nlohmann/json.hpp>

#include <cstddef>
#include <string_view>

#ifndef HYDRO_FUZZ_SKIP_KNOWN
#define HYDRO_FUZZ_SKIP_KNOWN 1
#endif

namespace hydro::fuzz {

inline constexpr bool kSkipKnown = HYDRO_FUZZ_SKIP_KNOWN != 0;

// Finding 1: runs `entry` (the product's entry point); the out_of_range 406
// that escapes it is skipped while kSkipKnown and otherwise rethrown, which
// terminates the process like the daemon.
template <class Fn>
void guard_number_overflow(Fn&& entry) {
  try {
    entry();
  } catch (const nlohmann::json::out_of_range& e) {
    if (!kSkipKnown || e.id != 406) throw;
  }
}

// Finding 2: more than `bound` nested "(" or NOT anywhere in the text (a
// rule is a JSON string, so the whole input is scanned; over-approximates).
inline bool has_deep_rule(std::string_view text, std::size_t bound = 64) {
  std::size_t open = 0, nots = 0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '(') {
      if (++open > bound) return true;
    } else if (c == ')') {
      if (open > 0) --open;
    } else if ((c == 'n' || c == 'N') && i + 3 <= text.size() &&
               (text[i + 1] == 'o' || text[i + 1] == 'O') &&
               (text[i + 2] == 't' || text[i + 2] == 'T')) {
      if (++nots > bound) return true;
    }
  }
  return false;
}

}  // namespace hydro::fuzz
