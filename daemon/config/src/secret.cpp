#include "hydro/config/secret.hpp"

#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

namespace hydro::config {
namespace {
constexpr off_t kMaxSecretBytes = 4096;
}  // namespace

std::string read_secret_file(ObjectReader& r, std::string_view file_key, const std::string& file) {
  struct stat st {};
  if (::stat(file.c_str(), &st) != 0) {
    r.error(file_key, "cannot stat \"" + file + "\": " + std::strerror(errno));
    return {};
  }
  // Bounded: a device such as /dev/zero, or a huge file, was read until
  // memory ran out.
  if (!S_ISREG(st.st_mode)) {
    r.error(file_key, "\"" + file + "\" is not a regular file");
    return {};
  }
  if (st.st_size > kMaxSecretBytes) {
    r.error(file_key, "\"" + file + "\" is " + std::to_string(st.st_size) +
                          " bytes; a secret file holds at most " + std::to_string(kMaxSecretBytes));
    return {};
  }
  if ((st.st_mode & S_IROTH) != 0) {
    std::ostringstream mode;
    mode << std::oct << (st.st_mode & 0777);
    r.error(file_key, "\"" + file + "\" is readable by every user (mode 0" + mode.str() +
                          "); restrict it, e.g. chmod 600");
    return {};
  }
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    r.error(file_key, "cannot read \"" + file + "\": " + std::strerror(errno));
    return {};
  }
  // Read at most one byte past the bound, in case the file grew since stat().
  std::string secret(static_cast<std::size_t>(kMaxSecretBytes) + 1, '\0');
  in.read(secret.data(), static_cast<std::streamsize>(secret.size()));
  secret.resize(static_cast<std::size_t>(in.gcount()));
  if (secret.size() > static_cast<std::size_t>(kMaxSecretBytes)) {
    r.error(file_key, "\"" + file + "\" is over " + std::to_string(kMaxSecretBytes) + " bytes");
    return {};
  }
  while (!secret.empty() && (secret.back() == '\n' || secret.back() == '\r')) secret.pop_back();
  if (secret.empty()) r.error(file_key, "\"" + file + "\" is empty");
  return secret;
}

}  // namespace hydro::config
