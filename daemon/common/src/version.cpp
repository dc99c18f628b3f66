#include "hydro/common/version.hpp"

#include <cstdio>
#include <string_view>

#include "hydro/common/version_info.hpp"  // generated (cmake/version.cmake)

namespace hydro::version {

std::string text() {
  std::string t = version_info::kVersion;
  if (*version_info::kRevision != '\0') t += std::string(" (git ") + version_info::kRevision + ")";
  return t;
}

bool requested(int argc, const char* const* argv) {
  return argc >= 2 && (std::string_view(argv[1]) == "--version" || std::string_view(argv[1]) == "-V");
}

int print(const char* program) {
  const std::string l = std::string(program) + " " + text() + "\n";
  return std::fputs(l.c_str(), stdout) < 0 || std::fflush(stdout) != 0 ? 1 : 0;
}

}  // namespace hydro::version
