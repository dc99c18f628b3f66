#pragma once
// Names for table-driven gtest cases, so a failure reads "Table/AppConfigErrors
// .NamesThePath/socket_mode_must_be_a_string_13" instead of "/13" over a
// "32-byte object <...>" dump. Use as INSTANTIATE_TEST_SUITE_P's generator:
//   [](const auto& i) { return hydro::test::param_name(i.param.error, i.index); }
#include <cctype>
#include <cstddef>
#include <string>
#include <string_view>

namespace hydro::test {

// Letters and digits of `text` kept, every other run one '_', cut at 48
// characters; the index appended keeps names unique.
inline std::string param_name(std::string_view text, std::size_t index) {
  std::string out;
  for (const char c : text) {
    if (out.size() >= 48) break;
    if (std::isalnum(static_cast<unsigned char>(c))) {
      out += c;
    } else if (!out.empty() && out.back() != '_') {
      out += '_';
    }
  }
  if (!out.empty() && out.back() != '_') out += '_';
  return out + std::to_string(index);
}

}  // namespace hydro::test
