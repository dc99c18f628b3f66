// Codec of the hydro-bridge serial protocol (PROTOCOL.md): CRC, line assembly,
// frame parsing and formatting. Freestanding C++14: no STL, no heap, no
// exceptions, so the very same code runs on the Mega 2560 and in hydrod.
#pragma once

#include <stddef.h>
#include <stdint.h>

namespace hydro {
namespace protocol {

namespace limits {
#define HYDRO_LIMIT(name, value) constexpr uint32_t name = value;
#include "hydro/protocol/commands.def"
}  // namespace limits

// A frame buffer must hold the longest line plus its '\n'.
constexpr size_t kMaxFrame = limits::max_line + 1;
// "*XXXX" closing every line.
constexpr size_t kCrcTail = 5;
// Most tokens after the word in one frame (HELLO's reply carries 11).
constexpr uint8_t kMaxArgs = 16;

enum class Command : uint8_t {
#define HYDRO_COMMAND(id, ident, text, min_args, max_args, doc) ident = id,
#include "hydro/protocol/commands.def"
};

enum class Channel : uint8_t {
#define HYDRO_CHANNEL(index, name, max_ms, dosing) name = index,
#include "hydro/protocol/commands.def"
};

enum class Nak : uint8_t {
#define HYDRO_NAK(ident, text) ident,
#include "hydro/protocol/commands.def"
};

enum class Err : uint8_t {
#define HYDRO_ERR(name) name,
#include "hydro/protocol/commands.def"
};

enum class ResetCause : uint8_t {
#define HYDRO_RESET_CAUSE(ident, text) ident,
#include "hydro/protocol/commands.def"
};

enum class Reply : uint8_t {
#define HYDRO_REPLY(ident, text) ident,
#include "hydro/protocol/commands.def"
};

enum class Event : uint8_t {
#define HYDRO_EVENT(ident, text) ident,
#include "hydro/protocol/commands.def"
};

enum class Field : uint8_t {
#define HYDRO_FIELD(ident, text) ident,
#include "hydro/protocol/commands.def"
};

enum class PulseEnd : uint8_t {
#define HYDRO_PULSE_END(name) name,
#include "hydro/protocol/commands.def"
};

enum class FailsafeReason : uint8_t {
#define HYDRO_FAILSAFE_REASON(name) name,
#include "hydro/protocol/commands.def"
};

enum class Relays : uint8_t {
#define HYDRO_RELAYS(name) name,
#include "hydro/protocol/commands.def"
};

constexpr uint8_t kChannelCount = 0
#define HYDRO_CHANNEL(index, name, max_ms, dosing) +1
#include "hydro/protocol/commands.def"
    ;

// Every channel, in table order (for range-for loops on either side).
constexpr Channel kChannels[kChannelCount] = {
#define HYDRO_CHANNEL(index, name, max_ms, dosing) Channel::name,
#include "hydro/protocol/commands.def"
};

constexpr uint8_t kCommandCount = 0
#define HYDRO_COMMAND(id, ident, text, min_args, max_args, doc) +1
#include "hydro/protocol/commands.def"
    ;

constexpr uint32_t max_pulse_ms(Channel channel) {
  switch (channel) {
#define HYDRO_CHANNEL(index, name, max_ms, dosing) \
  case Channel::name:                              \
    return max_ms;
#include "hydro/protocol/commands.def"
  }
  return 0;
}

// Dosing channels share the one-pump-at-a-time interlock.
constexpr bool is_dosing(Channel channel) {
  switch (channel) {
#define HYDRO_CHANNEL(index, name, max_ms, dosing) \
  case Channel::name:                              \
    return dosing != 0;
#include "hydro/protocol/commands.def"
  }
  return false;
}

constexpr uint8_t min_args(Command command) {
  switch (command) {
#define HYDRO_COMMAND(id, ident, text, min, max, doc) \
  case Command::ident:                                \
    return min;
#include "hydro/protocol/commands.def"
  }
  return 0;
}

constexpr uint8_t max_args(Command command) {
  switch (command) {
#define HYDRO_COMMAND(id, ident, text, min, max, doc) \
  case Command::ident:                                \
    return max;
#include "hydro/protocol/commands.def"
  }
  return 0;
}

// Wire names ("PULSE", "ph_up", "crc", "busy", "WDT").
const char* name(Command command);
const char* name(Channel channel);
const char* name(Nak nak);
const char* name(Err err);
const char* name(ResetCause cause);
const char* name(Reply reply);            // "OK"
const char* name(Event event);            // "BOOT"
const char* name(Field field);            // "echo_us"
const char* name(PulseEnd end);           // "timer"
const char* name(FailsafeReason reason);  // "host_timeout"
const char* name(Relays relays);          // "low"
// HELLO's key for a channel's compiled cap: "max_ph_up".
const char* max_field(Channel channel);

// CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no final xor.
constexpr uint16_t kCrcInit = 0xFFFF;
constexpr uint16_t crc16_update(uint16_t crc, uint8_t byte) {
  crc = static_cast<uint16_t>(crc ^ static_cast<uint16_t>(byte << 8));
  for (uint8_t bit = 0; bit < 8; ++bit) {
    crc = (crc & 0x8000U) != 0 ? static_cast<uint16_t>((static_cast<uint32_t>(crc) << 1) ^ 0x1021U)
                               : static_cast<uint16_t>(crc << 1);
  }
  return crc;
}
constexpr uint16_t crc16(const char* data, size_t size) {
  uint16_t crc = kCrcInit;
  for (size_t i = 0; i < size; ++i) {
    crc = crc16_update(crc, static_cast<uint8_t>(data[i]));
  }
  return crc;
}

// A view of one token inside a line; valid as long as the line is.
struct Token {
  const char* data = nullptr;
  uint8_t size = 0;

  bool equals(const char* text) const;
  bool is_na() const { return equals("NA"); }
};

// Decimal digits only (no sign), at most 4294967295.
bool parse_u32(Token token, uint32_t& value);
bool find_command(Token token, Command& command);
bool find_channel(Token token, Channel& channel);

enum class FrameKind : uint8_t {
  numbered,    // "<seq> ..." : a command, or the reply to one
  event,       // "! ..."     : unsolicited, from the firmware
  unnumbered,  // "? ..."     : a NAK to a line whose seq was unreadable
};

struct Frame {
  FrameKind kind = FrameKind::unnumbered;
  uint16_t seq = 0;  // 1..65535 when kind == numbered
  Token word;        // command name, or OK / ERR / NAK, or the event name
  uint8_t argc = 0;
  Token args[kMaxArgs];

  // The value of a "key=value" argument; false when absent.
  bool field(const char* key, Token& value) const;
  bool field_u32(const char* key, uint32_t& value) const;
};

enum class ParseStatus : uint8_t {
  ok,
  bad_crc,     // well-formed, but the CRC does not match
  bad_syntax,  // no "*XXXX", bad seq, empty token, non-printable byte, too many tokens
};

// Parses one line without its '\n' (as LineAssembler delivers it). The frame's
// tokens point into `line`. On bad_crc, `out.kind`/`out.seq` are still filled
// when the sequence number was readable, so a NAK can echo it.
ParseStatus parse_frame(const char* line, size_t size, Frame& out);

// Collects bytes into lines. Feed every received byte; on Result::line the
// line (without '\n'; every '\r' dropped) is in data()/size() until the next
// feed. Empty lines are ignored. A line longer than limits::max_line is
// discarded up to its '\n', which then yields Result::too_long.
class LineAssembler {
 public:
  enum class Result : uint8_t { pending, line, too_long };

  Result feed(char byte);
  const char* data() const { return buffer_; }
  size_t size() const { return size_; }
  void reset();

 private:
  char buffer_[limits::max_line];
  size_t size_ = 0;
  bool discarding_ = false;
  bool delivered_ = false;
};

// Formats one frame into a caller buffer, token by token, then finish() adds
// "*CRC\n". Once something does not fit, every later call is ignored and
// finish() returns 0, so a caller can chain without checking each step.
class FrameWriter {
 public:
  FrameWriter(char* buffer, size_t capacity);

  FrameWriter& begin(uint16_t seq);         // "<seq>"
  FrameWriter& begin_event();               // "!"
  FrameWriter& begin_unnumbered();          // "?"
  FrameWriter& word(const char* text);      // " text"
  FrameWriter& value(uint32_t number);      // " 689"
  FrameWriter& number(const char* key, uint32_t number);  // " key=689"
  FrameWriter& text(const char* key, const char* text);   // " key=text"
  FrameWriter& na(const char* key);                       // " key=NA"
  FrameWriter& hex(const char* key, uint16_t number);     // " key=02AF"
  // The same with the words and keys of the table.
  FrameWriter& word(Reply reply) { return word(name(reply)); }
  FrameWriter& word(Event event) { return word(name(event)); }
  FrameWriter& word(Command command) { return word(name(command)); }
  FrameWriter& word(Err err) { return word(name(err)); }
  FrameWriter& word(Nak nak) { return word(name(nak)); }
  FrameWriter& number(Field key, uint32_t number) { return this->number(name(key), number); }
  FrameWriter& text(Field key, const char* text) { return this->text(name(key), text); }
  FrameWriter& na(Field key) { return na(name(key)); }
  FrameWriter& hex(Field key, uint16_t number) { return hex(name(key), number); }

  // Length of the frame including '\n', or 0 if it exceeded the buffer or
  // limits::max_line.
  size_t finish();

 private:
  void put(char c);
  void put(const char* text);
  void put_u32(uint32_t number);
  void put_hex16(uint16_t number);

  char* buffer_;
  size_t capacity_;
  size_t size_ = 0;
  bool overflow_ = false;
};

}  // namespace protocol
}  // namespace hydro
