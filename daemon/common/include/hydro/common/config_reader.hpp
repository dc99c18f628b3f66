#pragma once
// Config as data: every section of hydrod's JSON file is parsed into plain
// structs through this reader. It never throws on bad content; it collects
// every problem with the JSON path where it was found, so a grower sees all
// mistakes at once and a file with any error is never applied.
#include <nlohmann/json.hpp>

#include <cstdint>
#include <initializer_list>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace hydro::config {

struct Issue {
  std::string path;     // e.g. "fis.inputs[1].terms[2].points[3]"
  std::string message;  // e.g. "x must not decrease"
  [[nodiscard]] std::string str() const { return path + ": " + message; }
};

class Issues {
 public:
  void error(std::string path, std::string message);
  void warning(std::string path, std::string message);
  [[nodiscard]] bool ok() const { return errors_.empty(); }
  [[nodiscard]] const std::vector<Issue>& errors() const { return errors_; }
  [[nodiscard]] const std::vector<Issue>& warnings() const { return warnings_; }
  // All errors, one per line.
  [[nodiscard]] std::string str() const;

 private:
  std::vector<Issue> errors_;
  std::vector<Issue> warnings_;
};

// Parses JSON text that may contain // and /* */ comments (our shipped configs
// are commented). Throws std::runtime_error naming `origin`, line and column.
nlohmann::json parse_json_text(std::string_view text, std::string_view origin);
// The largest config file read: the shipped ones are a few kB; an 80 MB
// one held hydrod's loop for 1.5 s on reload.
inline constexpr long kMaxConfigBytes = 1024 * 1024;
// The text of a config file. Refuses, before any blocking read, anything but
// a regular file (a FIFO, a directory, /dev/zero behind a symlink) and files
// above kMaxConfigBytes; throws std::runtime_error naming the file and why.
std::string read_config_file(const std::string& file);
// Reads and parses a file; throws std::runtime_error naming the file on failure.
nlohmann::json load_json_file(const std::string& file);

// A view of one JSON object at a path. Absent objects are allowed (every
// getter then returns its default), so whole sections may be omitted.
// Unknown keys are errors: a typo in a safety limit must not be silently
// ignored. Call finish() after reading all keys.
class ObjectReader {
 public:
  ObjectReader(const nlohmann::json* value, std::string path, Issues& issues);

  [[nodiscard]] const std::string& path() const { return path_; }
  [[nodiscard]] bool present() const { return value_ != nullptr; }
  [[nodiscard]] bool has(std::string_view key) const;
  [[nodiscard]] std::string child_path(std::string_view key) const;

  // Numbers: must be finite and within [lo, hi].
  double number(std::string_view key, double fallback, double lo, double hi);
  std::optional<double> optional_number(std::string_view key, double lo, double hi);
  double required_number(std::string_view key, double lo, double hi);
  std::int64_t integer(std::string_view key, std::int64_t fallback, std::int64_t lo,
                       std::int64_t hi);
  bool boolean(std::string_view key, bool fallback);
  std::string string(std::string_view key, std::string fallback, bool allow_empty = true);
  std::string required_string(std::string_view key);
  // String that must be one of `choices`.
  std::string choice(std::string_view key, std::string fallback,
                     std::initializer_list<std::string_view> choices);
  std::string choice(std::string_view key, std::string fallback,
                     std::span<const std::string_view> choices);

  ObjectReader object(std::string_view key);  // absent -> reader of an absent object
  // Raw access to an array member (nullptr if absent; error if not an array).
  const nlohmann::json* array(std::string_view key, bool required = false);
  const nlohmann::json* raw(std::string_view key) const;

  void error(std::string_view key, std::string message);
  [[nodiscard]] std::size_t issue_count() const { return issues_.errors().size(); }
  // Reports every key not read so far as an error.
  void finish();

 private:
  const nlohmann::json* member(std::string_view key, std::string_view expected_type,
                               bool required);
  const nlohmann::json* value_;
  std::string path_;
  Issues& issues_;
  std::vector<std::string> seen_;
};

// Path helpers: join("fis", "inputs") == "fis.inputs"; index("a", 2) == "a[2]".
std::string join(std::string_view base, std::string_view key);
std::string index(std::string_view base, std::size_t i);

}  // namespace hydro::config
