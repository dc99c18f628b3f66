// The shared line codec (firmware-bridge/protocol) as both sides use it: bytes
// through LineAssembler, each line through parse_frame; a frame that parses
// is written again with FrameWriter and must parse back to the same frame.
#include <charconv>
#include <cstring>
#include <string>
#include <vector>

#include "protocol_input.hpp"
#include "hydro/protocol/codec.h"

namespace hp = hydro::protocol;
using hydro::fuzz::ProtocolInput;

namespace {

std::string str(hp::Token t) { return {t.data, t.size}; }

struct Plain {
  hp::FrameKind kind;
  std::uint16_t seq;
  std::string word;
  std::vector<std::string> args;
  bool operator==(const Plain&) const = default;
};
Plain plain(const hp::Frame& f) {
  Plain p{f.kind, f.seq, str(f.word), {}};
  for (std::uint8_t i = 0; i < f.argc; ++i) p.args.push_back(str(f.args[i]));
  return p;
}

void check_frame(const std::string& line) {
  hp::Frame frame;
  const auto status = hp::parse_frame(line.data(), line.size(), frame);
  if (status != hp::ParseStatus::ok) return;
  HYDRO_FUZZ_CHECK(line.size() <= hp::limits::max_line, "%zu bytes", line.size());
  HYDRO_FUZZ_CHECK(frame.argc <= hp::kMaxArgs, "argc %u", frame.argc);
  if (frame.kind == hp::FrameKind::numbered) HYDRO_FUZZ_CHECK(frame.seq >= 1, "seq 0");

  // The table's lookups agree with its names.
  hp::Command command;
  if (hp::find_command(frame.word, command))
    HYDRO_FUZZ_CHECK(str(frame.word) == hp::name(command), "%s", line.c_str());
  for (std::uint8_t i = 0; i < frame.argc; ++i) {
    const hp::Token arg = frame.args[i];
    hp::Channel channel;
    if (hp::find_channel(arg, channel))
      HYDRO_FUZZ_CHECK(str(arg) == hp::name(channel), "%s", line.c_str());
    // parse_u32 accepts exactly the decimal numbers of at most 10 digits
    // (leading zeros count) that fit 32 bits.
    std::uint32_t ours = 0, ref = 0;
    const bool ok = hp::parse_u32(arg, ours);
    const auto [end, ec] = std::from_chars(arg.data, arg.data + arg.size, ref);
    const bool ref_ok = ec == std::errc() && end == arg.data + arg.size && arg.size <= 10;
    HYDRO_FUZZ_CHECK(ok == ref_ok && (!ok || ours == ref), "parse_u32(%s)", str(arg).c_str());
    // field() finds the first "key=" argument.
    const auto eq = str(arg).find('=');
    if (eq != std::string::npos && eq > 0) {
      const std::string key = str(arg).substr(0, eq);
      hp::Token value;
      HYDRO_FUZZ_CHECK(frame.field(key.c_str(), value), "field %s", key.c_str());
    }
  }

  // Written again, the frame reads back the same.
  const Plain before = plain(frame);
  char buffer[hp::kMaxFrame];
  hp::FrameWriter w(buffer, sizeof buffer);
  if (frame.kind == hp::FrameKind::numbered) w.begin(frame.seq);
  else if (frame.kind == hp::FrameKind::event) w.begin_event();
  else w.begin_unnumbered();
  w.word(before.word.c_str());
  for (const auto& a : before.args) w.word(a.c_str());
  const std::size_t size = w.finish();
  HYDRO_FUZZ_CHECK(size > 0, "%s does not fit when written again", line.c_str());
  HYDRO_FUZZ_CHECK(buffer[size - 1] == '\n', "no newline");
  hp::Frame again;
  HYDRO_FUZZ_CHECK(hp::parse_frame(buffer, size - 1, again) == hp::ParseStatus::ok, "%.*s",
                   static_cast<int>(size), buffer);
  HYDRO_FUZZ_CHECK(plain(again) == before, "%s", line.c_str());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const ProtocolInput in = hydro::fuzz::split_mode(hydro::fuzz::as_text(data, size));
  std::string bytes;
  if (in.raw) bytes = in.body;
  else hydro::fuzz::for_each_line(in.body, [&](std::string_view l) { bytes += hydro::fuzz::seal(l, false); });

  hp::LineAssembler assembler;
  for (char c : bytes) {
    const auto r = assembler.feed(c);
    if (r != hp::LineAssembler::Result::line) continue;
    HYDRO_FUZZ_CHECK(assembler.size() > 0 && assembler.size() <= hp::limits::max_line, "%zu",
                     assembler.size());
    HYDRO_FUZZ_CHECK(std::memchr(assembler.data(), '\n', assembler.size()) == nullptr &&
                         std::memchr(assembler.data(), '\r', assembler.size()) == nullptr,
                     "line with a line end");
    check_frame(std::string(assembler.data(), assembler.size()));
  }
  // The FrameWriter never writes past its buffer, whatever the capacity.
  if (!in.body.empty()) {
    const std::size_t capacity = static_cast<unsigned char>(in.body[0]) % (hp::kMaxFrame + 8);
    std::vector<char> small(capacity);
    hp::FrameWriter w(small.data(), capacity);
    std::string text(in.body.substr(0, 120));
    for (auto& c : text) if (c == '\0') c = ' ';
    w.begin(static_cast<std::uint16_t>(size)).word(text.c_str()).number("k", 4294967295U).hex("h", 0xABCD);
    const std::size_t n = w.finish();
    HYDRO_FUZZ_CHECK(n <= capacity, "%zu > %zu", n, capacity);
  }
  return 0;
}
