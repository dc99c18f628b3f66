#include <gtest/gtest.h>

#include <ostream>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "hydro/protocol/codec.h"

namespace hp = hydro::protocol;
namespace {

std::string_view view(hp::Token token) { return {token.data, token.size}; }

// Appends "*CRC" computed here, the way any sender must.
std::string framed(std::string_view body) {
  char crc[8];
  std::snprintf(crc, sizeof crc, "*%04X", hp::crc16(body.data(), body.size()));
  return std::string(body) + crc;
}

static_assert(hp::crc16("123456789", 9) == 0x29B1, "CRC-16/CCITT-FALSE check value");
static_assert(hp::crc16("", 0) == 0xFFFF, "CRC of nothing is the init value");
static_assert(hp::max_pulse_ms(hp::Channel::ph_up) == 3000);
static_assert(hp::is_dosing(hp::Channel::ab_mix) && !hp::is_dosing(hp::Channel::water));

TEST(Crc, KnownVectors) {
  struct Case {
    std::string_view data;
    uint16_t crc;
  };
  // The fourth, a real command body, was computed outside this code base
  // with Python's CRC-CCITT (poly 0x1021, no reflection; init 0xFFFF makes it
  // CRC-16/CCITT-FALSE, whose check value is the first case):
  //   python3 -c "import binascii; print(hex(binascii.crc_hqx(b'7 PULSE ph_up 689', 0xFFFF)))"
  //   -> 0xb9f5 (a bit-by-bit loop over the same polynomial gives the same).
  for (const Case& c : {Case{"123456789", 0x29B1}, Case{"A", 0xB915}, Case{"", 0xFFFF},
                        Case{"7 PULSE ph_up 689", 0xB9F5}}) {
    EXPECT_EQ(hp::crc16(c.data.data(), c.data.size()), c.crc) << c.data;
  }
}

struct ParseCase {
  const char* name;
  std::string line;
  hp::ParseStatus status;
  hp::FrameKind kind = hp::FrameKind::numbered;
  uint16_t seq = 0;
  std::string_view word = {};
  std::vector<std::string_view> args = {};
};
// ctest lists a case by this, not as a dump of its bytes.
void PrintTo(const ParseCase& c, std::ostream* os) { *os << c.name; }

class Parse : public ::testing::TestWithParam<ParseCase> {};

TEST_P(Parse, Line) {
  const ParseCase& c = GetParam();
  hp::Frame frame;
  const hp::ParseStatus status = hp::parse_frame(c.line.data(), c.line.size(), frame);
  ASSERT_EQ(status, c.status) << c.line;
  if (status == hp::ParseStatus::bad_syntax) return;
  EXPECT_EQ(frame.kind, c.kind);
  EXPECT_EQ(frame.seq, c.seq);
  if (status == hp::ParseStatus::bad_crc) return;
  EXPECT_EQ(view(frame.word), c.word);
  ASSERT_EQ(frame.argc, c.args.size());
  for (size_t i = 0; i < c.args.size(); ++i) EXPECT_EQ(view(frame.args[i]), c.args[i]);
}

std::string lower_crc(std::string line) {
  for (size_t i = line.size() - 4; i < line.size(); ++i) {
    line[i] = static_cast<char>(std::tolower(static_cast<unsigned char>(line[i])));
  }
  return line;
}

using PS = hp::ParseStatus;
using FK = hp::FrameKind;
INSTANTIATE_TEST_SUITE_P(
    Codec, Parse,
    ::testing::Values(
        ParseCase{"command", framed("7 PULSE ph_up 689"), PS::ok, FK::numbered, 7, "PULSE",
                  {"ph_up", "689"}},
        ParseCase{"no_args", framed("65535 PING"), PS::ok, FK::numbered, 65535, "PING"},
        ParseCase{"reply", framed("7 OK PULSE ch=ph_up ms=689"), PS::ok, FK::numbered, 7, "OK",
                  {"PULSE", "ch=ph_up", "ms=689"}},
        ParseCase{"event", framed("! DONE ch=water ms=5 end=timer"), PS::ok, FK::event, 0,
                  "DONE", {"ch=water", "ms=5", "end=timer"}},
        ParseCase{"unnumbered", framed("? NAK long"), PS::ok, FK::unnumbered, 0, "NAK",
                  {"long"}},
        ParseCase{"lowercase_crc", lower_crc(framed("1 STOP")), PS::ok, FK::numbered, 1, "STOP"},
        ParseCase{"sixteen_args", framed("1 X a b c d e f g h i j k l m n o p"), PS::ok,
                  FK::numbered, 1, "X",
                  {"a", "b", "c", "d", "e", "f", "g", "h", "i", "j", "k", "l", "m", "n", "o", "p"}},
        ParseCase{"bad_crc_keeps_seq", "12 PULSE ph_up 689*0000", PS::bad_crc, FK::numbered, 12},
        ParseCase{"bad_crc_bad_seq", "x2 PING*0000", PS::bad_crc, FK::unnumbered, 0},
        ParseCase{"flipped_byte", [] { auto s = framed("3 PULSE ph_up 600"); s[12] = '9'; return s; }(),
                  PS::bad_crc, FK::numbered, 3},
        ParseCase{"no_crc", "7 PING", PS::bad_syntax},
        ParseCase{"short_crc", "7 PING*12", PS::bad_syntax},
        ParseCase{"non_hex_crc", "7 PING*12G4", PS::bad_syntax},
        ParseCase{"only_crc", framed(""), PS::bad_syntax},
        ParseCase{"seq_only", framed("7"), PS::bad_syntax},
        ParseCase{"seq_zero", framed("0 PING"), PS::bad_syntax},
        ParseCase{"seq_too_big", framed("65536 PING"), PS::bad_syntax},
        ParseCase{"seq_leading_zero", framed("07 PING"), PS::bad_syntax},
        ParseCase{"seq_not_number", framed("x PING"), PS::bad_syntax},
        ParseCase{"double_space", framed("7  PING"), PS::bad_syntax},
        ParseCase{"leading_space", framed(" 7 PING"), PS::bad_syntax},
        ParseCase{"trailing_space", framed("7 PING "), PS::bad_syntax},
        ParseCase{"star_in_body", framed("7 PI*G"), PS::bad_syntax},
        ParseCase{"control_byte", framed(std::string("7 PI\x01G")), PS::bad_syntax},
        ParseCase{"high_byte", framed(std::string("7 PI\xC3G")), PS::bad_syntax},
        ParseCase{"seventeen_args", framed("1 X a b c d e f g h i j k l m n o p q"),
                  PS::bad_syntax},
        ParseCase{"over_max_line", framed("1 X " + std::string(hp::limits::max_line, 'a')),
                  PS::bad_syntax}),
    [](const auto& param_info) { return std::string(param_info.param.name); });

TEST(Frame, FieldsMatchWholeKeys) {
  const std::string line = framed("5 OK STATUS ph_up=12 ph=7 water=NA up_ms=4294967295");
  hp::Frame frame;
  ASSERT_EQ(hp::parse_frame(line.data(), line.size(), frame), PS::ok);
  uint32_t value = 0;
  EXPECT_TRUE(frame.field_u32("ph", value));
  EXPECT_EQ(value, 7U);
  EXPECT_TRUE(frame.field_u32("ph_up", value));
  EXPECT_EQ(value, 12U);
  EXPECT_TRUE(frame.field_u32("up_ms", value));
  EXPECT_EQ(value, 4294967295U);
  hp::Token token;
  ASSERT_TRUE(frame.field("water", token));
  EXPECT_TRUE(token.is_na());
  EXPECT_FALSE(frame.field_u32("water", value));
  EXPECT_FALSE(frame.field("ph_", token));
  EXPECT_FALSE(frame.field("STATUS", token));  // a bare word is no field
}

// A NUL inside a token must not walk the comparison past the shorter text.
TEST(Token, EqualsStopsAtTheTextsEnd) {
  const char data[] = {'!', '\0', 'x'};
  const hp::Token token{data, 3};
  EXPECT_FALSE(token.equals("!"));
  const std::string bad_crc = std::string("!\0x PING", 8) + "*0000";
  hp::Frame frame;
  EXPECT_EQ(hp::parse_frame(bad_crc.data(), bad_crc.size(), frame), PS::bad_crc);
}

TEST(ParseU32, Table) {
  struct Case {
    std::string_view text;
    bool ok;
    uint32_t value;
  };
  for (const Case& c : {Case{"0", true, 0}, Case{"689", true, 689}, Case{"007", true, 7},
                        Case{"4294967295", true, 4294967295U}, Case{"4294967296", false, 0},
                        Case{"99999999999", false, 0}, Case{"", false, 0}, Case{"-1", false, 0},
                        Case{"+1", false, 0}, Case{"1.5", false, 0}, Case{"12a", false, 0}}) {
    hp::Token token{c.text.data(), static_cast<uint8_t>(c.text.size())};
    uint32_t value = 12345;
    EXPECT_EQ(hp::parse_u32(token, value), c.ok) << c.text;
    if (c.ok) {
      EXPECT_EQ(value, c.value) << c.text;
    }
  }
}

TEST(Names, LookupsRoundTrip) {
  for (uint8_t i = 0; i < hp::kChannelCount; ++i) {
    const auto channel = static_cast<hp::Channel>(i);
    const char* text = hp::name(channel);
    hp::Channel found;
    ASSERT_TRUE(hp::find_channel({text, static_cast<uint8_t>(std::strlen(text))}, found));
    EXPECT_EQ(found, channel);
  }
  for (uint8_t id = 1; id <= hp::kCommandCount; ++id) {
    const auto command = static_cast<hp::Command>(id);
    const char* text = hp::name(command);
    hp::Command found;
    ASSERT_TRUE(hp::find_command({text, static_cast<uint8_t>(std::strlen(text))}, found));
    EXPECT_EQ(found, command);
  }
  hp::Command command;
  EXPECT_FALSE(hp::find_command({"ping", 4}, command));  // names are case-sensitive
  EXPECT_FALSE(hp::find_command({"PIN", 3}, command));
  hp::Channel channel;
  EXPECT_FALSE(hp::find_channel({"ph_upx", 6}, channel));
}

// Everything the writer produces, the parser reads back unchanged.
TEST(FrameWriter, RoundTrips) {
  char buffer[hp::kMaxFrame];
  struct Case {
    size_t (*write)(hp::FrameWriter&);
    std::string_view expected_body;
  };
  const Case cases[] = {
      {[](hp::FrameWriter& w) { return w.begin(7).word("PULSE").word("ph_up").value(689).finish(); },
       "7 PULSE ph_up 689"},
      {[](hp::FrameWriter& w) {
         return w.begin(65535).word("OK").word("READ").number("ph", 0).na("tds").number("n", 9).finish();
       },
       "65535 OK READ ph=0 tds=NA n=9"},
      {[](hp::FrameWriter& w) { return w.begin_event().word("BOOT").text("reset", "WDT").finish(); },
       "! BOOT reset=WDT"},
      {[](hp::FrameWriter& w) { return w.begin_unnumbered().word("NAK").word("long").finish(); },
       "? NAK long"},
      {[](hp::FrameWriter& w) { return w.begin(3).word("NAK").word("crc").hex("want", 0x02AF).finish(); },
       "3 NAK crc want=02AF"},
  };
  for (const Case& c : cases) {
    hp::FrameWriter writer(buffer, sizeof buffer);
    const size_t size = c.write(writer);
    ASSERT_EQ(size, c.expected_body.size() + hp::kCrcTail + 1) << c.expected_body;
    const std::string line(buffer, size);
    EXPECT_EQ(line, framed(c.expected_body) + "\n");
    hp::Frame frame;
    EXPECT_EQ(hp::parse_frame(buffer, size - 1, frame), PS::ok) << line;
  }
}

TEST(FrameWriter, RefusesWhatDoesNotFit) {
  char small[12];
  hp::FrameWriter tiny(small, sizeof small);
  EXPECT_EQ(tiny.begin(1).word("PING").finish(), 12U);  // "1 PING*XXXX\n" fills it exactly
  EXPECT_EQ(tiny.begin(10).word("PING").finish(), 0U);
  EXPECT_EQ(tiny.begin(1).word("A-LONGER-WORD").word("X").finish(), 0U);

  char big[512];
  hp::FrameWriter writer(big, sizeof big);
  const std::string body(hp::limits::max_line - hp::kCrcTail - 2, 'a');  // "1 " + body fits
  EXPECT_EQ(writer.begin(1).word(body.c_str()).finish(), hp::limits::max_line + 1);
  const std::string longer = body + "a";
  EXPECT_EQ(writer.begin(1).word(longer.c_str()).finish(), 0U);
  // A new begin() clears the overflow.
  EXPECT_GT(writer.begin(2).word("PING").finish(), 0U);
}

// Feeds `input` byte by byte; records each result that is not `pending`.
std::vector<std::string> assemble(hp::LineAssembler& assembler, std::string_view input) {
  std::vector<std::string> out;
  for (char c : input) {
    switch (assembler.feed(c)) {
      case hp::LineAssembler::Result::pending:
        break;
      case hp::LineAssembler::Result::line:
        out.emplace_back(assembler.data(), assembler.size());
        break;
      case hp::LineAssembler::Result::too_long:
        out.emplace_back("<too_long>");
        break;
    }
  }
  return out;
}

TEST(LineAssembler, Table) {
  const std::string max(hp::limits::max_line, 'x');
  struct Case {
    const char* name;
    std::string input;
    std::vector<std::string> lines;
  };
  const Case cases[] = {
      {"one", "1 PING*ABCD\n", {"1 PING*ABCD"}},
      {"crlf", "1 PING*ABCD\r\n", {"1 PING*ABCD"}},
      {"partial_then_rest", "1 PI", {}},
      {"two_in_one_read", "a\nb\n", {"a", "b"}},
      {"empty_lines_ignored", "\n\r\n\n", {}},
      {"exactly_max", max + "\n", {max}},
      {"over_long_discarded_once", max + "yyyy\nnext\n", {"<too_long>", "next"}},
      {"very_long", std::string(1000, 'z') + "\nok\n", {"<too_long>", "ok"}},
      {"garbage_between", "\x01\xff~~\n1 PING*ABCD\n" + std::string(1, '\0') + "\n", {"\x01\xff~~", "1 PING*ABCD", std::string(1, '\0')}},
  };
  for (const Case& c : cases) {
    hp::LineAssembler assembler;
    EXPECT_EQ(assemble(assembler, c.input), c.lines) << c.name;
  }
}

TEST(LineAssembler, PartialFeedsAcrossCalls) {
  hp::LineAssembler assembler;
  EXPECT_TRUE(assemble(assembler, "12 PUL").empty());
  EXPECT_TRUE(assemble(assembler, "SE ph_u").empty());
  EXPECT_EQ(assemble(assembler, "p 5*0000\n3"), std::vector<std::string>{"12 PULSE ph_up 5*0000"});
  EXPECT_EQ(assemble(assembler, "\n"), std::vector<std::string>{"3"});
}

// Garbage between frames costs only the garbage: the frames still parse.
TEST(LineAssembler, FramesSurviveNoise) {
  const std::string a = framed("1 PING");
  const std::string b = framed("2 STATUS");
  const std::string stream = "\x13\x11noise\n" + a + "\n" + std::string(300, '#') + "\n" + b + "\r\n";
  hp::LineAssembler assembler;
  const auto lines = assemble(assembler, stream);
  ASSERT_EQ(lines.size(), 4U);
  std::vector<PS> statuses;
  for (const std::string& line : lines) {
    hp::Frame frame;
    statuses.push_back(line == "<too_long>" ? PS::bad_syntax
                                            : hp::parse_frame(line.data(), line.size(), frame));
  }
  EXPECT_EQ(statuses, (std::vector<PS>{PS::bad_syntax, PS::ok, PS::bad_syntax, PS::ok}));
}

// Bytes the codec must survive, biased towards the ones that mean something.
char random_byte(std::mt19937& rng) {
  static const char kSpecial[] = "0123456789ABCDEFabcdef *!?=\n\r";
  const auto pick = std::uniform_int_distribution<int>(0, 3)(rng);
  if (pick == 0) return static_cast<char>(std::uniform_int_distribution<int>(0, 255)(rng));
  if (pick == 1) return static_cast<char>(std::uniform_int_distribution<int>(' ', '~')(rng));
  return kSpecial[std::uniform_int_distribution<size_t>(0, sizeof kSpecial - 2)(rng)];
}

// Random streams through LineAssembler and parse_frame (built with ASan and
// UBSan, so any read outside the line fails the test): lines stay within the
// limit, a parsed frame's tokens lie inside its line and re-format to the same
// body. Bounded by fixed seeds and sizes.
TEST(Fuzz, RandomStreamsStayInBounds) {
  for (uint32_t seed = 1; seed <= 200; ++seed) {
    std::mt19937 rng(seed);
    hp::LineAssembler assembler;
    std::string stream;
    for (int i = 0; i < 4000; ++i) {
      // Mostly noise, with real frames (some of them then damaged) mixed in.
      if (std::uniform_int_distribution<int>(0, 40)(rng) == 0) {
        stream += framed(std::to_string(std::uniform_int_distribution<int>(1, 65535)(rng)) + " PULSE ph_up 5") + "\n";
      } else {
        stream += random_byte(rng);
      }
    }
    for (char byte : stream) {
      if (assembler.feed(byte) != hp::LineAssembler::Result::line) continue;
      const std::string line(assembler.data(), assembler.size());  // exact-size copy for ASan
      ASSERT_LE(line.size(), hp::limits::max_line);
      hp::Frame frame;
      if (hp::parse_frame(line.data(), line.size(), frame) != PS::ok) continue;
      ASSERT_LE(frame.argc, hp::kMaxArgs);
      const auto inside = [&](hp::Token t) {
        return t.size > 0 && t.data >= line.data() && t.data + t.size <= line.data() + line.size();
      };
      ASSERT_TRUE(inside(frame.word)) << line;
      char out[hp::kMaxFrame];
      hp::FrameWriter writer(out, sizeof out);
      if (frame.kind == hp::FrameKind::numbered) writer.begin(frame.seq);
      if (frame.kind == hp::FrameKind::event) writer.begin_event();
      if (frame.kind == hp::FrameKind::unnumbered) writer.begin_unnumbered();
      writer.word(std::string(view(frame.word)).c_str());
      for (uint8_t i = 0; i < frame.argc; ++i) {
        ASSERT_TRUE(inside(frame.args[i])) << line;
        writer.word(std::string(view(frame.args[i])).c_str());
      }
      const size_t size = writer.finish();
      ASSERT_EQ(size, line.size() + 1) << line;
      ASSERT_EQ(std::string_view(out, size - hp::kCrcTail - 1),
                std::string_view(line).substr(0, line.size() - hp::kCrcTail));
    }
  }
}

// CRC-16 catches every single-bit error: a flipped frame never parses as
// another frame (only a hex digit's case may flip, which changes nothing).
TEST(Fuzz, EverySingleBitFlipIsCaught) {
  const std::string frames[] = {framed("7 PULSE ph_up 900"), framed("65535 PULSE water 120000"),
                                framed("1 READ 15"), framed("12 STOP")};
  for (const std::string& good : frames) {
    for (size_t i = 0; i < good.size(); ++i) {
      for (int bit = 0; bit < 8; ++bit) {
        std::string bad = good;
        bad[i] = static_cast<char>(bad[i] ^ (1 << bit));
        hp::Frame frame;
        if (hp::parse_frame(bad.data(), bad.size(), frame) != PS::ok) continue;
        EXPECT_GE(i, good.size() - 4) << bad;
        EXPECT_EQ(std::tolower(static_cast<unsigned char>(bad[i])),
                  std::tolower(static_cast<unsigned char>(good[i])))
            << bad;
      }
    }
  }
}

}  // namespace
