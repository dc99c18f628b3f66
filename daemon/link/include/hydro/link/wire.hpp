#pragma once
// The host's side of the line protocol (firmware-bridge/PROTOCOL.md) over the
// shared codec (hydro::protocol): requests framed, reply and event lines
// decoded into owned tokens that outlive the receive buffer.
#include "hydro/protocol/codec.h"

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

namespace hydro::link::wire {

inline constexpr int kProtocolVersion = static_cast<int>(protocol::limits::protocol_version);

using Command = protocol::Command;
inline std::string_view command_name(Command c) { return protocol::name(c); }

// "<seq> <WORD> [args...]*<crc>\n"
std::string encode_request(std::uint16_t seq, Command cmd, const std::vector<std::string>& args);

struct Line {
  enum class Kind : std::uint8_t { ok, err, nak, event };
  Kind kind = Kind::ok;
  std::optional<std::uint16_t> seq;  // nullopt for events and for "? NAK"
  std::string word;                  // command echoed by OK/ERR, event name
  std::string code;                  // ERR code or NAK reason
  std::vector<std::pair<std::string, std::string>> fields;  // key=value tokens, in order
  [[nodiscard]] const std::string* field(std::string_view key) const;
};
enum class LineError : std::uint8_t { crc, syntax };
std::variant<Line, LineError> decode_line(std::string_view line);

// Cuts a byte stream into lines. A line longer than the protocol's maximum is
// dropped up to its '\n' and reported, as the firmware does with NAK long.
class LineSplitter {
 public:
  struct Piece {
    std::string line;
    bool too_long = false;
  };
  std::vector<Piece> feed(std::string_view bytes);
  void reset() { assembler_.reset(); }

 private:
  protocol::LineAssembler assembler_;
};

}  // namespace hydro::link::wire
