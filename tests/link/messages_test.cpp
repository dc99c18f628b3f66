// Typed decoding of firmware lines: NA stays "no value", and every malformed
// field is an error that names it.
#include "hydro/link/messages.hpp"

#include "frames.hpp"

#include <gtest/gtest.h>

#include <ostream>

namespace hydro::link {
namespace {

wire::Line line(const std::string& framed) {
  std::string l = framed;
  l.pop_back();  // '\n'
  auto d = wire::decode_line(l);
  EXPECT_TRUE(std::holds_alternative<wire::Line>(d)) << framed;
  return std::holds_alternative<wire::Line>(d) ? std::get<wire::Line>(d) : wire::Line{};
}

TEST(Messages, HelloDecodesEveryField) {
  auto h = decode_hello(line(test::reply(3, test::hello_fields())));
  ASSERT_TRUE(h.ok()) << h.error().message;
  EXPECT_EQ(h->fw, "hydro-bridge/1.0.0");
  EXPECT_EQ(h->proto, test::kProto);
  EXPECT_EQ(h->board, "mega2560");
  EXPECT_EQ(h->max_ms(Channel::ph_up), 3000);
  EXPECT_EQ(h->max_ms(Channel::water), 120000);
  EXPECT_EQ(h->host_timeout_ms, 5000);
  EXPECT_EQ(h->reset_cause, "POWER");
  EXPECT_EQ(h->relays, RelayPolarity::active_high);
}

struct BadCase {
  const char* name;
  std::string rest;
  std::string message;
};
// ctest lists a case by this, not as a dump of its bytes.
void PrintTo(const BadCase& c, std::ostream* os) { *os << c.name; }

class BadReply : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadReply, NamesTheField) {
  const auto& c = GetParam();
  const auto l = line(test::reply(3, c.rest));
  std::string got;
  if (l.word == "READ") got = decode_read(l).error().message;
  if (l.word == "STATUS") got = decode_status(l).error().message;
  if (l.word == "HELLO") got = decode_hello(l).error().message;
  if (l.word == "PULSE") got = decode_pulse(l).error().message;
  EXPECT_EQ(got, c.message);
}

INSTANTIATE_TEST_SUITE_P(
    Cases, BadReply,
    ::testing::Values(
        BadCase{"read_missing", "OK READ ph=1 tds=2 temp=3 n=9", "bad READ reply: field echo_us missing"},
        BadCase{"read_over_adc", "OK READ ph=1024 tds=2 temp=3 echo_us=5 n=9",
                "bad READ reply: field ph not an integer in [0, 1023]: '1024'"},
        BadCase{"read_negative", "OK READ ph=-1 tds=2 temp=3 echo_us=5 n=9",
                "bad READ reply: field ph not an integer in [0, 1023]: '-1'"},
        BadCase{"read_n_na", "OK READ ph=1 tds=2 temp=3 echo_us=5 n=NA",
                "bad READ reply: field n NA where a number is required"},
        BadCase{"status_text", "OK STATUS ph_up=x ph_down=0 ab_mix=0 water=0 failsafe=0 crc_err=0 nak=0 dup=0 long_lines=0 up_ms=1",
                "bad STATUS reply: field ph_up not an integer in [0, 2147483647]: 'x'"},
        BadCase{"status_failsafe", "OK STATUS ph_up=0 ph_down=0 ab_mix=0 water=0 failsafe=2 crc_err=0 nak=0 dup=0 long_lines=0 up_ms=1",
                "bad STATUS reply: field failsafe not an integer in [0, 1]: '2'"},
        BadCase{"pulse_channel", "OK PULSE ch=nutrient ms=5", "bad PULSE reply: field ch unknown channel 'nutrient'"},
        BadCase{"hello_relays", "OK HELLO fw=x proto=2 board=b max_ph_up=1 max_ph_down=1 max_ab_mix=1 max_water=1 timeout=5000 reset=POWER relays=mid",
                "bad HELLO reply: field relays is 'mid', expected high or low"}),
    [](const auto& p) { return std::string(p.param.name); });

TEST(Messages, ReadKeepsNaAsNoValue) {
  auto r = decode_read(line(test::reply(3, "OK READ ph=NA tds=0 temp=NA echo_us=NA n=9")));
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->ph_raw, std::nullopt);
  EXPECT_EQ(r->tds_raw, 0);
  EXPECT_EQ(r->temp_raw, std::nullopt);
  EXPECT_EQ(r->echo_us, std::nullopt);
  EXPECT_EQ(r->samples, 9);
}

TEST(Messages, StatusAndEvents) {
  auto s = decode_status(line(test::reply(
      3, "OK STATUS ph_up=0 ph_down=0 ab_mix=4200 water=0 failsafe=1 crc_err=2 nak=3 dup=1 long_lines=0 up_ms=99")));
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ(s->remaining(Channel::ab_mix), 4200);
  EXPECT_TRUE(s->failsafe);
  EXPECT_EQ(s->naks, 3);
  auto boot = decode_event(line(test::event("BOOT fw=hydro-bridge/1.0.0 proto=2 reset=WDT")));
  ASSERT_TRUE(boot && std::holds_alternative<BootEvent>(*boot));
  EXPECT_EQ(std::get<BootEvent>(*boot).reset_cause, "WDT");
  EXPECT_FALSE(decode_event(line(test::event("DONE ch=ph_up"))).has_value());
  // DONE's end is typed from commands.def; a word outside it is no DONE.
  for (auto [text, end] : {std::pair{"stop", protocol::PulseEnd::stop},
                           std::pair{"failsafe", protocol::PulseEnd::failsafe}}) {
    auto done = decode_event(line(test::event(std::string("DONE ch=ab_mix ms=700 end=") + text)));
    ASSERT_TRUE(done && std::holds_alternative<DoneEvent>(*done)) << text;
    EXPECT_EQ(std::get<DoneEvent>(*done).end, end);
  }
  EXPECT_FALSE(decode_event(line(test::event("DONE ch=ab_mix ms=700 end=melted"))).has_value());
  EXPECT_FALSE(decode_event(line(test::event("SNOW depth=3"))).has_value());
}

TEST(Wire, RequestFramesRoundTripThroughTheCodec) {
  const auto f = wire::encode_request(689, wire::Command::pulse, {"ph_up", "689"});
  const auto s = test::parse_sent(f);
  ASSERT_TRUE(s.valid) << f;
  EXPECT_EQ(s.seq, 689);
  EXPECT_EQ(s.word, "PULSE");
  EXPECT_EQ(s.args, (std::vector<std::string>{"ph_up", "689"}));
  EXPECT_EQ(wire::encode_request(1, wire::Command::ping, {}), test::framed("1 PING"));
}

TEST(Wire, RejectsMalformedReplies) {
  const std::vector<std::string> bad{"3 OK", "3 ERR PULSE", "OK PING", "! ", "3 NAK", "3 MAYBE PING",
                                     "! DONE ph_up", "3 OK PING up_ms"};
  for (const auto& body : bad) {
    std::string l = test::framed(body);
    l.pop_back();
    auto d = wire::decode_line(l);
    EXPECT_TRUE(std::holds_alternative<wire::LineError>(d)) << body;
  }
}

}  // namespace
}  // namespace hydro::link
