#pragma once
// Helpers shared by the harnesses: the check every harness uses for its
// invariants, and reading an input as text lines.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

namespace hydro::fuzz {

inline std::string_view as_text(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

// An invariant the harness checks: on failure print it and abort, which
// libFuzzer reports as a crash with the input saved.
#define HYDRO_FUZZ_CHECK(cond, ...)                                                      \
  do {                                                                                   \
    if (!(cond)) {                                                                       \
      std::fprintf(stderr, "fuzz invariant failed: %s (%s:%d)\n", #cond, __FILE__, __LINE__); \
      std::fprintf(stderr, __VA_ARGS__);                                                 \
      std::fputc('\n', stderr);                                                          \
      std::abort();                                                                      \
    }                                                                                    \
  } while (0)

// Calls fn(line) for every line of `body` (without '\n'); a last line without
// '\n' counts too.
template <class Fn>
void for_each_line(std::string_view body, Fn&& fn) {
  while (!body.empty()) {
    const std::size_t nl = body.find('\n');
    fn(body.substr(0, nl));
    if (nl == std::string_view::npos) break;
    body.remove_prefix(nl + 1);
  }
}

}  // namespace hydro::fuzz
