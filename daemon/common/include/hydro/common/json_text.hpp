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

// Never throws on any input (only std::bad_alloc). The error's message is
// printable() text: nlohmann quotes the bytes it last read, which may be
// anything the sender put there.
Parsed parse(std::string_view text, const Options& options = {});

// The one way JSON becomes text in hydrod (replies, MQTT and Blynk payloads,
// log lines). nlohmann's plain dump() throws type_error 316 on a string that
// is not valid UTF-8, which would take the daemon down for one outside byte;
// here such a byte becomes U+FFFD. indent as nlohmann's (-1: one line).
std::string dump(const nlohmann::json& value, int indent = -1);

// The longest prefix of `text` of at most max_bytes that does not end inside
// a UTF-8 character: where a name is cut for a message, the message stays
// valid UTF-8.
std::string_view utf8_prefix(std::string_view text, std::size_t max_bytes);

// Outside text fit to echo into a message, a log line or a JSON string:
// valid UTF-8 characters are kept, control characters (newline, NUL, ESC,
// DEL, ...) and bytes that are not valid UTF-8 are written as \xNN, so it can
// neither split nor forge a log line; cut on a character boundary after
// max_bytes of input, with "..." when cut.
std::string printable(std::string_view text, std::size_t max_bytes = 200);

}  // namespace hydro::json_text
