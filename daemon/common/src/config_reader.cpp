#include "hydro/common/config_reader.hpp"

#include "hydro/common/json_text.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>

namespace hydro::config {

using nlohmann::json;

void Issues::error(std::string path, std::string message) {
  errors_.push_back({std::move(path), std::move(message)});
}
void Issues::warning(std::string path, std::string message) {
  warnings_.push_back({std::move(path), std::move(message)});
}
std::string Issues::str() const {
  std::string out;
  for (const auto& e : errors_) {
    if (!out.empty()) out += '\n';
    out += e.str();
  }
  return out;
}

json parse_json_text(std::string_view text, std::string_view origin) {
  auto parsed = json_text::parse(text, {.comments = true});
  if (!parsed.ok()) {
    const auto& e = *parsed.error;
    throw std::runtime_error(std::string(origin) + ":" + std::to_string(e.line) + ":" +
                             std::to_string(e.column) + ": invalid JSON: " + e.message);
  }
  return std::move(parsed.value);
}

namespace {

const char* file_kind(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

}  // namespace

std::string read_config_file(const std::string& file) {
  // O_NONBLOCK: opening a FIFO for reading would wait for a writer (hydrod's
  // loop blocked on a SIGHUP reload). Only then is it known what the file is.
  const int fd = ::open(file.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) throw std::runtime_error(file + ": cannot open file: " + std::strerror(errno));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0)
    throw std::runtime_error(file + ": cannot stat: " + std::strerror(errno));
  if (!S_ISREG(st.st_mode))
    throw std::runtime_error(file + ": is " + file_kind(st.st_mode) +
                             ", not a regular file; a config must be a JSON file");
  const auto too_big = [&] {
    return std::runtime_error(file + ": larger than " + std::to_string(kMaxConfigBytes) +
                              " bytes; a config is a few kB of JSON");
  };
  if (st.st_size > kMaxConfigBytes) throw too_big();
  // At most one byte past the bound, in case the file grew since fstat.
  std::string text;
  std::array<char, 65536> chunk{};
  for (;;) {
    const auto n = ::read(fd, chunk.data(), chunk.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw std::runtime_error(file + ": cannot read: " + std::strerror(errno));
    if (n == 0) break;
    text.append(chunk.data(), static_cast<std::size_t>(n));
    if (text.size() > static_cast<std::size_t>(kMaxConfigBytes)) throw too_big();
  }
  return text;
}

json load_json_file(const std::string& file) {
  return parse_json_text(read_config_file(file), file);
}

std::string join(std::string_view base, std::string_view key) {
  if (base.empty()) return std::string(key);
  return std::string(base) + "." + std::string(key);
}
std::string index(std::string_view base, std::size_t i) {
  return std::string(base) + "[" + std::to_string(i) + "]";
}

ObjectReader::ObjectReader(const json* value, std::string path, Issues& issues)
    : value_(value), path_(std::move(path)), issues_(issues) {
  if (value_ != nullptr && !value_->is_object()) {
    issues_.error(path_.empty() ? "(root)" : path_,
                  std::string("must be an object, not ") + value_->type_name());
    value_ = nullptr;
  }
}

bool ObjectReader::has(std::string_view key) const {
  return value_ != nullptr && value_->contains(key);
}

std::string ObjectReader::child_path(std::string_view key) const { return join(path_, key); }

const json* ObjectReader::raw(std::string_view key) const {
  if (value_ == nullptr) return nullptr;
  auto it = value_->find(key);
  return it == value_->end() ? nullptr : &*it;
}

void ObjectReader::error(std::string_view key, std::string message) {
  issues_.error(child_path(key), std::move(message));
}

const json* ObjectReader::member(std::string_view key, std::string_view expected_type,
                                 bool required) {
  seen_.emplace_back(key);
  const json* v = raw(key);
  if (v == nullptr) {
    if (required) error(key, "is required");
    return nullptr;
  }
  bool ok = false;
  if (expected_type == "number") ok = v->is_number();
  else if (expected_type == "integer") ok = v->is_number_integer() ||
                                            (v->is_number_float() && std::floor(v->get<double>()) == v->get<double>());
  else if (expected_type == "boolean") ok = v->is_boolean();
  else if (expected_type == "string") ok = v->is_string();
  else if (expected_type == "object") ok = v->is_object();
  else if (expected_type == "array") ok = v->is_array();
  if (!ok) {
    const bool vowel = expected_type == "integer" || expected_type == "object" ||
                       expected_type == "array";
    error(key, std::string("must be ") + (vowel ? "an " : "a ") + std::string(expected_type) +
                   ", not " + v->type_name());
    return nullptr;
  }
  return v;
}

static std::string fmt_num(double v) {
  std::ostringstream ss;
  ss << v;
  return ss.str();
}

std::optional<double> ObjectReader::optional_number(std::string_view key, double lo, double hi) {
  const json* v = member(key, "number", false);
  if (v == nullptr) return std::nullopt;
  const double d = v->get<double>();
  if (!std::isfinite(d)) {
    error(key, "must be a finite number");
    return std::nullopt;
  }
  if (d < lo || d > hi) {
    error(key, "must be within [" + fmt_num(lo) + ", " + fmt_num(hi) + "], got " + fmt_num(d));
    return std::nullopt;
  }
  return d;
}

double ObjectReader::number(std::string_view key, double fallback, double lo, double hi) {
  return optional_number(key, lo, hi).value_or(fallback);
}

double ObjectReader::required_number(std::string_view key, double lo, double hi) {
  if (!has(key)) {
    seen_.emplace_back(key);
    error(key, "is required");
    return lo;
  }
  return optional_number(key, lo, hi).value_or(lo);
}

std::int64_t ObjectReader::integer(std::string_view key, std::int64_t fallback, std::int64_t lo,
                                   std::int64_t hi) {
  const json* v = member(key, "integer", false);
  if (v == nullptr) return fallback;
  // Only numbers that fit int64 are converted: converting a larger double
  // (1e308) is undefined behaviour, and a larger unsigned
  // (18446744073709551615) would wrap to -1. Those are reported as given.
  std::optional<std::int64_t> d;
  if (v->is_number_unsigned()) {
    if (v->get<std::uint64_t>() <=
        static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()))
      d = v->get<std::int64_t>();
  } else if (v->is_number_integer()) {
    d = v->get<std::int64_t>();
  } else if (const double x = v->get<double>(); x >= -0x1p63 && x < 0x1p63) {
    d = static_cast<std::int64_t>(x);
  }
  if (!d || *d < lo || *d > hi) {
    error(key, "must be within [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
                   (d ? std::to_string(*d) : v->dump()));
    return fallback;
  }
  return *d;
}

bool ObjectReader::boolean(std::string_view key, bool fallback) {
  const json* v = member(key, "boolean", false);
  return v == nullptr ? fallback : v->get<bool>();
}

std::string ObjectReader::string(std::string_view key, std::string fallback, bool allow_empty) {
  const json* v = member(key, "string", false);
  if (v == nullptr) return fallback;
  auto s = v->get<std::string>();
  if (!allow_empty && s.empty()) {
    error(key, "must not be empty");
    return fallback;
  }
  return s;
}

std::string ObjectReader::required_string(std::string_view key) {
  const json* v = member(key, "string", true);
  if (v == nullptr) return {};
  auto s = v->get<std::string>();
  if (s.empty()) error(key, "must not be empty");
  return s;
}

std::string ObjectReader::choice(std::string_view key, std::string fallback,
                                 std::initializer_list<std::string_view> choices) {
  return choice(key, std::move(fallback), std::span(choices.begin(), choices.size()));
}

std::string ObjectReader::choice(std::string_view key, std::string fallback,
                                 std::span<const std::string_view> choices) {
  const json* v = member(key, "string", false);
  if (v == nullptr) return fallback;
  auto s = v->get<std::string>();
  for (auto c : choices)
    if (c == s) return s;
  std::string list;
  for (auto c : choices) list += (list.empty() ? "" : ", ") + std::string(c);
  error(key, "must be one of " + list + ", got \"" + s + "\"");
  return fallback;
}

ObjectReader ObjectReader::object(std::string_view key) {
  return ObjectReader(member(key, "object", false), child_path(key), issues_);
}

const json* ObjectReader::array(std::string_view key, bool required) {
  return member(key, "array", required);
}

void ObjectReader::finish() {
  if (value_ == nullptr) return;
  for (const auto& [k, v] : value_->items()) {
    if (std::find(seen_.begin(), seen_.end(), k) == seen_.end())
      issues_.error(child_path(k), "unknown key");
  }
}

}  // namespace hydro::config
