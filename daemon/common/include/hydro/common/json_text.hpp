#pragma once
// The one way text becomes JSON in hydroctl. Every entry point (config files,
// persistent state, the control socket, MQTT and Blynk commands, the offline
// buffer, mega-sim's control channel, hydroctl's replies) parses through
// here, so none of them can be killed by input: nlohmann's number overflow
// (`1e999` throws out_of_range 406, not parse_error) and nesting deep enough to
// overflow the stack when the value is later copied, compared or dumped (all
// recursive) both come back as an ordinary error naming line and column.
#include <nlohmann/json.hpp>

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

namespace hydro::json_text {

// Deeper than anything hydroctl reads (a FIS config is 6 levels), shallow
// enough that every recursive nlohmann operation stays far from the stack's end.
inline constexpr std::size_t kMaxDepth = 64;

struct Options {
  bool comments = false;  // allow // and /* */ (our shipped configs are commented)
  std::size_t max_depth = kMaxDepth;
};

struct Error {
  std::size_t line = 1;    // 1-based
  std::size_t column = 1;  // 1-based, in bytes
  std::string message;     // e.g. "number overflow parsing '1e999'"
  // "line 1, column 7: number overflow parsing '1e999'"
  [[nodiscard]] std::string str() const;
};

struct Parsed {
  nlohmann::json value;         // null when error is set
  std::optional<Error> error;
  [[nodiscard]] bool ok() const { return !error.has_value(); }
};

// Never throws on any input (only std::bad_alloc).
Parsed parse(std::string_view text, const Options& options = {});

}  // namespace hydro::json_text
