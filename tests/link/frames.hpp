#pragma once
// Firmware-side lines for the link tests, framed with the real codec.
#include "hydro/protocol/codec.h"

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

namespace hydro::link::test {

inline std::string framed(const std::string& body) {
  char crc[8];
  std::snprintf(crc, sizeof crc, "*%04X\n", protocol::crc16(body.data(), body.size()));
  return body + crc;
}
inline std::string reply(std::uint16_t seq, const std::string& rest) {
  return framed(std::to_string(seq) + " " + rest);
}
inline std::string event(const std::string& rest) { return framed("! " + rest); }

// The protocol version this build speaks, unless a test wants another.
constexpr int kProto = static_cast<int>(protocol::limits::protocol_version);

inline std::string hello_fields(int proto = kProto, const std::string& reset = "POWER") {
  return "OK HELLO fw=hydro-bridge/1.0.0 proto=" + std::to_string(proto) +
         " board=mega2560 max_ph_up=3000 max_ph_down=3000 max_ab_mix=8000 max_water=120000"
         " timeout=5000 reset=" + reset + " relays=high";
}
inline std::string status_fields(bool failsafe = false) {
  return std::string("OK STATUS ph_up=0 ph_down=0 ab_mix=0 water=0 failsafe=") +
         (failsafe ? "1" : "0") + " crc_err=0 nak=0 dup=0 long_lines=0 up_ms=1200";
}

// A frame the host sent, parsed back with the codec.
struct Sent {
  bool valid = false;
  std::uint16_t seq = 0;
  std::string word;
  std::vector<std::string> args;
};
inline Sent parse_sent(const std::string& frame) {
  Sent s;
  std::string line = frame;
  if (!line.empty() && line.back() == '\n') line.pop_back();
  protocol::Frame f;
  if (protocol::parse_frame(line.data(), line.size(), f) != protocol::ParseStatus::ok ||
      f.kind != protocol::FrameKind::numbered) {
    return s;
  }
  s.valid = true;
  s.seq = f.seq;
  s.word.assign(f.word.data, f.word.size);
  for (std::uint8_t i = 0; i < f.argc; ++i) s.args.emplace_back(f.args[i].data, f.args[i].size);
  return s;
}

}  // namespace hydro::link::test
