#pragma once
// How a fuzz input becomes bytes of the serial protocol (the codec, firmware
// and link targets).
#include <cstdio>
#include <string>
#include <string_view>

#include "fuzz_input.hpp"
#include "hydro/protocol/codec.h"

namespace hydro::fuzz {

// The line protocol's inputs are readable text so corpora can be written by
// hand: after an optional mode byte, one frame per '\n'-terminated line
// WITHOUT its "*XXXX" CRC, which is added here, so the fuzzer explores what
// lies behind the CRC check instead of guessing CRCs. A first byte 'R' sends
// the rest as raw bytes instead (CRC errors, over-long lines, garbage).
struct ProtocolInput {
  bool raw = false;
  std::string_view body;
};
inline ProtocolInput split_mode(std::string_view text) {
  if (!text.empty() && (text[0] == 'R' || text[0] == 'S')) return {text[0] == 'R', text.substr(1)};
  return {false, text};
}

inline std::string crc_tail(std::string_view body) {
  char tail[8];
  std::snprintf(tail, sizeof tail, "*%04X", protocol::crc16(body.data(), body.size()));
  return tail;
}

// One line of the body, sealed with its CRC unless raw. `line` has no '\n'.
inline std::string seal(std::string_view line, bool raw) {
  std::string out(line);
  if (!raw) out += crc_tail(line);
  out += '\n';
  return out;
}

}  // namespace hydro::fuzz
