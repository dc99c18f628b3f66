#include "hydro/protocol/codec.h"

namespace hydro {
namespace protocol {
namespace {

bool is_token_char(char c) { return c > ' ' && c <= '~' && c != '*'; }

int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

bool parse_hex16(const char* text, uint16_t& value) {
  uint16_t result = 0;
  for (size_t i = 0; i < 4; ++i) {
    const int digit = hex_digit(text[i]);
    if (digit < 0) return false;
    result = static_cast<uint16_t>((result << 4) | static_cast<uint16_t>(digit));
  }
  value = result;
  return true;
}

// Reads the seq token ("!", "?" or 1..65535) into `out`.
bool parse_seq(Token token, Frame& out) {
  if (token.equals("!")) {
    out.kind = FrameKind::event;
    return true;
  }
  if (token.equals("?")) {
    out.kind = FrameKind::unnumbered;
    return true;
  }
  uint32_t seq = 0;
  if (token.size > 5 || token.data[0] == '0' || !parse_u32(token, seq) || seq > 0xFFFFU) {
    return false;
  }
  out.kind = FrameKind::numbered;
  out.seq = static_cast<uint16_t>(seq);
  return true;
}

// The first token of `body`: up to the first space (or the end).
Token first_token(const char* body, size_t size) {
  size_t end = 0;
  while (end < size && body[end] != ' ') ++end;
  Token token;
  token.data = body;
  token.size = static_cast<uint8_t>(end);
  return token;
}

const char kHex[] = "0123456789ABCDEF";

}  // namespace

const char* name(Command command) {
  switch (command) {
#define HYDRO_COMMAND(id, ident, text, min, max, doc) \
  case Command::ident:                                \
    return text;
#include "hydro/protocol/commands.def"
  }
  return "?";
}

const char* name(Channel channel) {
  switch (channel) {
#define HYDRO_CHANNEL(index, text, max_ms, dosing) \
  case Channel::text:                              \
    return #text;
#include "hydro/protocol/commands.def"
  }
  return "?";
}

const char* name(Nak nak) {
  switch (nak) {
#define HYDRO_NAK(ident, text) \
  case Nak::ident:             \
    return text;
#include "hydro/protocol/commands.def"
  }
  return "?";
}

const char* name(Err err) {
  switch (err) {
#define HYDRO_ERR(text) \
  case Err::text:       \
    return #text;
#include "hydro/protocol/commands.def"
  }
  return "?";
}

const char* name(ResetCause cause) {
  switch (cause) {
#define HYDRO_RESET_CAUSE(ident, text) \
  case ResetCause::ident:              \
    return text;
#include "hydro/protocol/commands.def"
  }
  return "?";
}

const char* name(Reply reply) {
  switch (reply) {
#define HYDRO_REPLY(ident, text) \
  case Reply::ident:             \
    return text;
#include "hydro/protocol/commands.def"
  }
  return "?";
}

const char* name(Event event) {
  switch (event) {
#define HYDRO_EVENT(ident, text) \
  case Event::ident:             \
    return text;
#include "hydro/protocol/commands.def"
  }
  return "?";
}

const char* name(Field field) {
  switch (field) {
#define HYDRO_FIELD(ident, text) \
  case Field::ident:             \
    return text;
#include "hydro/protocol/commands.def"
  }
  return "?";
}

const char* name(PulseEnd end) {
  switch (end) {
#define HYDRO_PULSE_END(text) \
  case PulseEnd::text:        \
    return #text;
#include "hydro/protocol/commands.def"
  }
  return "?";
}

const char* name(FailsafeReason reason) {
  switch (reason) {
#define HYDRO_FAILSAFE_REASON(text) \
  case FailsafeReason::text:        \
    return #text;
#include "hydro/protocol/commands.def"
  }
  return "?";
}

const char* name(Relays relays) {
  switch (relays) {
#define HYDRO_RELAYS(text) \
  case Relays::text:       \
    return #text;
#include "hydro/protocol/commands.def"
  }
  return "?";
}

const char* max_field(Channel channel) {
  switch (channel) {
#define HYDRO_CHANNEL(index, text, max_ms, dosing) \
  case Channel::text:                              \
    return "max_" #text;
#include "hydro/protocol/commands.def"
  }
  return "?";
}

bool Token::equals(const char* text) const {
  for (uint8_t i = 0; i < size; ++i) {
    // A token may hold a NUL (the seq of a bad-CRC line is read unchecked):
    // stop at text's end, not only at the first difference.
    if (text[i] == '\0' || text[i] != data[i]) return false;
  }
  return text[size] == '\0';
}

bool parse_u32(Token token, uint32_t& value) {
  if (token.size == 0 || token.size > 10) return false;
  uint32_t result = 0;
  for (uint8_t i = 0; i < token.size; ++i) {
    const char c = token.data[i];
    if (c < '0' || c > '9') return false;
    const uint32_t digit = static_cast<uint32_t>(c - '0');
    if (result > (0xFFFFFFFFUL - digit) / 10U) return false;
    result = result * 10U + digit;
  }
  value = result;
  return true;
}

bool find_command(Token token, Command& command) {
#define HYDRO_COMMAND(id, ident, text, min, max, doc) \
  if (token.equals(text)) {                           \
    command = Command::ident;                         \
    return true;                                      \
  }
#include "hydro/protocol/commands.def"
  return false;
}

bool find_channel(Token token, Channel& channel) {
#define HYDRO_CHANNEL(index, text, max_ms, dosing) \
  if (token.equals(#text)) {                       \
    channel = Channel::text;                       \
    return true;                                   \
  }
#include "hydro/protocol/commands.def"
  return false;
}

bool Frame::field(const char* key, Token& value) const {
  for (uint8_t i = 0; i < argc; ++i) {
    const Token& arg = args[i];
    uint8_t k = 0;
    while (key[k] != '\0' && k < arg.size && arg.data[k] == key[k]) ++k;
    if (key[k] == '\0' && k < arg.size && arg.data[k] == '=') {
      value.data = arg.data + k + 1;
      value.size = static_cast<uint8_t>(arg.size - k - 1);
      return true;
    }
  }
  return false;
}

bool Frame::field_u32(const char* key, uint32_t& value) const {
  Token token;
  return field(key, token) && parse_u32(token, value);
}

ParseStatus parse_frame(const char* line, size_t size, Frame& out) {
  out = Frame{};
  uint16_t sent_crc = 0;
  if (size <= kCrcTail || size > limits::max_line || line[size - kCrcTail] != '*' ||
      !parse_hex16(line + size - kCrcTail + 1, sent_crc)) {
    return ParseStatus::bad_syntax;
  }
  const char* body = line;
  const size_t body_size = size - kCrcTail;
  if (crc16(body, body_size) != sent_crc) {
    if (!parse_seq(first_token(body, body_size), out)) out = Frame{};
    return ParseStatus::bad_crc;
  }

  // Tokens separated by exactly one space; index 0 is seq, 1 the word.
  uint8_t index = 0;
  size_t pos = 0;
  while (pos <= body_size) {
    size_t end = pos;
    while (end < body_size && body[end] != ' ') {
      if (!is_token_char(body[end])) return ParseStatus::bad_syntax;
      ++end;
    }
    if (end == pos) return ParseStatus::bad_syntax;  // empty token
    Token token;
    token.data = body + pos;
    token.size = static_cast<uint8_t>(end - pos);
    if (index == 0) {
      if (!parse_seq(token, out)) return ParseStatus::bad_syntax;
    } else if (index == 1) {
      out.word = token;
    } else if (out.argc < kMaxArgs) {
      out.args[out.argc++] = token;
    } else {
      return ParseStatus::bad_syntax;
    }
    ++index;
    pos = end + 1;
  }
  return index >= 2 ? ParseStatus::ok : ParseStatus::bad_syntax;
}

void LineAssembler::reset() {
  size_ = 0;
  discarding_ = false;
  delivered_ = false;
}

LineAssembler::Result LineAssembler::feed(char byte) {
  if (delivered_) {
    size_ = 0;
    delivered_ = false;
  }
  if (byte == '\r') return Result::pending;
  if (byte == '\n') {
    if (discarding_) {
      reset();
      return Result::too_long;
    }
    if (size_ == 0) return Result::pending;
    delivered_ = true;
    return Result::line;
  }
  if (discarding_) return Result::pending;
  if (size_ == sizeof buffer_) {
    discarding_ = true;
    size_ = 0;
    return Result::pending;
  }
  buffer_[size_++] = byte;
  return Result::pending;
}

FrameWriter::FrameWriter(char* buffer, size_t capacity) : buffer_(buffer), capacity_(capacity) {}

void FrameWriter::put(char c) {
  if (size_ >= capacity_) {
    overflow_ = true;
    return;
  }
  buffer_[size_++] = c;
}

void FrameWriter::put(const char* text) {
  while (*text != '\0') put(*text++);
}

void FrameWriter::put_u32(uint32_t number) {
  char digits[10];
  uint8_t count = 0;
  do {
    digits[count++] = static_cast<char>('0' + static_cast<char>(number % 10U));
    number /= 10U;
  } while (number != 0);
  while (count > 0) put(digits[--count]);
}

FrameWriter& FrameWriter::begin(uint16_t seq) {
  size_ = 0;
  overflow_ = false;
  put_u32(seq);
  return *this;
}

FrameWriter& FrameWriter::begin_event() {
  size_ = 0;
  overflow_ = false;
  put('!');
  return *this;
}

FrameWriter& FrameWriter::begin_unnumbered() {
  size_ = 0;
  overflow_ = false;
  put('?');
  return *this;
}

FrameWriter& FrameWriter::word(const char* text) {
  put(' ');
  put(text);
  return *this;
}

FrameWriter& FrameWriter::value(uint32_t number) {
  put(' ');
  put_u32(number);
  return *this;
}

FrameWriter& FrameWriter::number(const char* key, uint32_t number) {
  put(' ');
  put(key);
  put('=');
  put_u32(number);
  return *this;
}

FrameWriter& FrameWriter::text(const char* key, const char* text) {
  put(' ');
  put(key);
  put('=');
  put(text);
  return *this;
}

FrameWriter& FrameWriter::na(const char* key) { return text(key, "NA"); }

void FrameWriter::put_hex16(uint16_t number) {
  for (int shift = 12; shift >= 0; shift -= 4) put(kHex[(static_cast<uint32_t>(number) >> shift) & 0xFU]);
}

FrameWriter& FrameWriter::hex(const char* key, uint16_t number) {
  put(' ');
  put(key);
  put('=');
  put_hex16(number);
  return *this;
}

size_t FrameWriter::finish() {
  if (overflow_ || size_ + kCrcTail > limits::max_line) return 0;
  const uint16_t crc = crc16(buffer_, size_);
  put('*');
  put_hex16(crc);
  put('\n');
  return overflow_ ? 0 : size_;
}

}  // namespace protocol
}  // namespace hydro
