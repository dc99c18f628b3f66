#pragma once
// A secret (password, token) read from a file only the service may read: a
// regular file, at most 4 KiB, not readable by others, trailing newlines
// dropped. Errors go to `file_key` of `r` and never contain the secret.
#include <string>
#include <string_view>

#include "hydro/common/config_reader.hpp"

namespace hydro::config {

std::string read_secret_file(ObjectReader& r, std::string_view file_key, const std::string& file);

}  // namespace hydro::config
