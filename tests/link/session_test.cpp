// The link's pure core under virtual time: every decision (open, write,
// close, owner callbacks) is observed as an effect, and time only moves when
// the test says so.
#include "hydro/link/messages.hpp"
#include "hydro/link/session.hpp"

#include "frames.hpp"
#include "virtual_time.hpp"

#include <gtest/gtest.h>

#include <ostream>
#include <optional>

namespace hydro::link {
namespace {

using namespace std::chrono_literals;
using test::event;
using test::parse_sent;
using test::reply;
using Time = Session::Time;

struct Harness {
  explicit Harness(SessionConfig cfg = {}, std::uint16_t first_seq = 100)
      : session(cfg, callbacks(), first_seq) {}

  Session::Callbacks callbacks() {
    return {[this](const HelloInfo& h, const StatusInfo& s) { ups.emplace_back(h, s); },
            [this](const std::string& r) { downs.push_back(r); },
            [this](const Event& e) { events.push_back(e); }};
  }

  void run() {
    for (auto& e : session.take_effects()) {
      if (std::holds_alternative<effect::Open>(e)) ++opens;
      if (std::holds_alternative<effect::Close>(e)) ++closes;
      if (auto* w = std::get_if<effect::Write>(&e)) sent.push_back(w->bytes);
      if (auto* c = std::get_if<effect::Call>(&e)) c->fn();
    }
  }
  void advance(std::chrono::milliseconds d) {
    test::advance(session, now, d, [this] { run(); });
  }
  void feed(const std::string& bytes) {
    session.received(now, bytes);
    run();
  }
  test::Sent last() const { return sent.empty() ? test::Sent{} : parse_sent(sent.back()); }
  void answer(const std::string& rest) { feed(reply(last().seq, rest)); }

  // start -> the port opens -> HELLO sent.
  void open() {
    session.start(now);
    run();
    session.opened(now);
    run();
  }
  // ... -> HELLO -> STATUS -> up.
  void link_up(bool failsafe = false) {
    open();
    ASSERT_EQ(last().word, "HELLO");
    answer(test::hello_fields());
    ASSERT_EQ(last().word, "STATUS");
    answer(test::status_fields(failsafe));
    ASSERT_TRUE(session.up());
  }
  template <class T = wire::Line>
  std::optional<Result<wire::Line>>* submit(wire::Command cmd, std::vector<std::string> args = {}) {
    results.emplace_back();
    auto* slot = &results.back();
    session.submit(now, cmd, std::move(args), [slot](Result<wire::Line> r) { *slot = std::move(r); });
    run();
    return slot;
  }

  Time now{};
  Session session;
  int opens = 0;
  int closes = 0;
  std::vector<std::string> sent;
  std::vector<std::pair<HelloInfo, StatusInfo>> ups;
  std::vector<std::string> downs;
  std::vector<Event> events;
  std::deque<std::optional<Result<wire::Line>>> results;
};

TEST(Session, HandshakeWaitsForBootBannerThenRetransmitsHelloAtOnce) {
  Harness h;
  h.session.start(h.now);
  h.run();
  EXPECT_EQ(h.opens, 1);
  h.session.opened(h.now);
  h.run();
  const auto first = h.last();
  ASSERT_EQ(first.word, "HELLO");
  // The Mega is in its bootloader: noise, no answer. Noise is not counted.
  h.feed("\x00\xff garbage\n");
  h.advance(100ms);
  h.feed(event("BOOT fw=hydro-bridge/1.0.0 proto=2 reset=EXT"));
  ASSERT_EQ(h.sent.size(), 2u) << "BOOT must trigger an immediate retry";
  EXPECT_EQ(h.last().seq, first.seq);
  EXPECT_EQ(h.sent[1], h.sent[0]);
  h.answer(test::hello_fields(test::kProto, "EXT"));
  h.answer(test::status_fields());
  ASSERT_EQ(h.ups.size(), 1u);
  EXPECT_EQ(h.ups[0].first.reset_cause, "EXT");
  EXPECT_EQ(h.ups[0].first.max_ms(Channel::ab_mix), 8000);
  EXPECT_FALSE(h.ups[0].second.failsafe);
  EXPECT_EQ(h.session.counters().malformed, 0);
  ASSERT_EQ(h.events.size(), 1u);
  EXPECT_TRUE(std::holds_alternative<BootEvent>(h.events[0]));
}

TEST(Session, HelloRetriedWhileBootingWithoutBanner) {
  Harness h;
  h.open();
  h.advance(1600ms);  // 250 ms timeouts: 6 retries during a 1.6 s bootloader
  EXPECT_EQ(h.sent.size(), 7u);
  for (const auto& s : h.sent) EXPECT_EQ(s, h.sent[0]);
  h.answer(test::hello_fields());
  h.answer(test::status_fields());
  EXPECT_TRUE(h.session.up());
  EXPECT_EQ(h.session.counters().timeouts, 0) << "bootloader time is not a link fault";
}

// The round trip of each reply, from the frame's last transmission (a
// retransmitted one counts from the retransmission): history_load.py samples
// it to report PING timing under load.
TEST(Session, EachReplyRecordsItsRoundTrip) {
  Harness h;
  h.link_up();
  const auto before = h.session.counters().replies;
  auto* r = h.submit(wire::Command::ping);
  h.advance(37ms);
  h.answer("OK PING up_ms=5");
  ASSERT_TRUE(r->has_value());
  EXPECT_EQ(h.session.counters().replies, before + 1);
  EXPECT_EQ(h.session.counters().last_rtt_us, 37'000);
  h.submit(wire::Command::ping);
  h.advance(250ms);  // timeout: sent again
  h.advance(12ms);
  h.answer("OK PING up_ms=5");
  EXPECT_EQ(h.session.counters().replies, before + 2);
  EXPECT_EQ(h.session.counters().last_rtt_us, 12'000);
}

TEST(Session, FailsafeLatchedIsReportedOnUp) {
  Harness h;
  h.link_up(true);
  ASSERT_EQ(h.ups.size(), 1u);
  EXPECT_TRUE(h.ups[0].second.failsafe);
}

TEST(Session, ProtocolVersionMismatchRefusesTheLink) {
  Harness h;
  h.open();
  h.answer(test::hello_fields(test::kProto + 1));
  EXPECT_FALSE(h.session.up());
  EXPECT_TRUE(h.ups.empty());
  EXPECT_EQ(h.closes, 1);
  ASSERT_EQ(h.downs.size(), 1u);
  EXPECT_NE(h.downs[0].find("protocol version mismatch"), std::string::npos) << h.downs[0];
  EXPECT_NE(h.downs[0].find("speaks protocol " + std::to_string(test::kProto + 1)), std::string::npos)
      << h.downs[0];
  // It keeps trying (a reflash may fix it) but reports the same reason only once.
  h.advance(500ms);
  EXPECT_EQ(h.opens, 2);
  h.session.opened(h.now);
  h.run();
  h.answer(test::hello_fields(test::kProto + 1));
  EXPECT_EQ(h.downs.size(), 1u);
}

TEST(Session, NoAnswerAfterOpenBacksOffExponentially) {
  SessionConfig cfg;
  Harness h(cfg);
  h.session.start(h.now);
  h.run();
  // Expected delay before each re-open: 0.5 s doubling up to 10 s.
  const std::vector<std::chrono::milliseconds> delays{500ms, 1000ms, 2000ms, 4000ms,
                                                      8000ms, 10000ms, 10000ms};
  for (std::size_t i = 0; i < delays.size(); ++i) {
    h.session.opened(h.now);
    h.run();
    h.advance(cfg.open_timeout);
    EXPECT_EQ(h.closes, static_cast<int>(i + 1));
    EXPECT_EQ(h.session.state(), Session::State::backoff);
    h.advance(delays[i] - 1ms);
    EXPECT_EQ(h.opens, static_cast<int>(i + 1)) << "re-opened too early, step " << i;
    h.advance(1ms);
    EXPECT_EQ(h.opens, static_cast<int>(i + 2)) << "step " << i;
  }
  ASSERT_EQ(h.downs.size(), 1u);
  EXPECT_NE(h.downs[0].find("no answer to HELLO"), std::string::npos) << h.downs[0];
}

// What the firmware does with each transmission of one PULSE.
enum class Answer {
  reply, nak, nak_want, nak_unnumbered, nak_syntax, nak_args, nak_unknown, silent, bad_crc, garbage,
  stray, err
};

struct RetryCase {
  const char* name;
  std::vector<Answer> answers;
  bool ok;                 // the request succeeded
  bool down;               // the link was declared down
  std::int64_t naks, retransmits, timeouts, crc_errors, malformed, stray;
};
// ctest lists a case by this, not as a dump of its bytes.
void PrintTo(const RetryCase& c, std::ostream* os) { *os << c.name; }

class Retransmission : public ::testing::TestWithParam<RetryCase> {};

TEST_P(Retransmission, SameSeqEveryTimeAndCountersMatch) {
  const RetryCase& c = GetParam();
  Harness h;
  h.link_up();
  const std::size_t before = h.sent.size();
  auto* result = h.submit(wire::Command::pulse, {"ph_up", "689"});
  const auto first = h.last();
  ASSERT_EQ(first.word, "PULSE");
  for (Answer a : c.answers) {
    ASSERT_EQ(h.last().seq, first.seq);
    ASSERT_EQ(h.sent.back(), h.sent[before]) << "a retransmission must repeat the frame byte for byte";
    switch (a) {
      case Answer::reply: h.answer("OK PULSE ch=ph_up ms=689"); break;
      case Answer::err: h.answer("ERR PULSE busy ch=ab_mix"); break;
      case Answer::nak: h.answer("NAK crc"); break;
      case Answer::nak_want: h.answer("NAK crc want=1A2B"); break;  // what the firmware sends
      case Answer::nak_unnumbered: h.feed(test::framed("? NAK syntax")); break;
      case Answer::nak_syntax: h.answer("NAK syntax"); break;
      case Answer::nak_args: h.answer("NAK args"); break;
      case Answer::nak_unknown: h.answer("NAK unknown"); break;
      case Answer::silent: h.advance(250ms); break;
      case Answer::bad_crc: {
        std::string line = reply(first.seq, "OK PULSE ch=ph_up ms=689");
        line[line.size() - 2] = line[line.size() - 2] == '0' ? '1' : '0';
        h.feed(line);
        h.advance(250ms);
        break;
      }
      case Answer::garbage: h.feed("\x01\x02 zz top *XYZW\nnot a frame\n"); h.advance(250ms); break;
      case Answer::stray: h.feed(reply(static_cast<std::uint16_t>(first.seq - 1), "OK PING up_ms=5")); h.advance(250ms); break;
    }
  }
  ASSERT_TRUE(result->has_value()) << "the request must be completed";
  EXPECT_EQ((*result)->ok(), c.ok);
  if (c.down) {
    EXPECT_FALSE(h.session.up());
    EXPECT_EQ(h.closes, 1);
    ASSERT_FALSE((*result)->ok());
    EXPECT_EQ((*result)->error().kind, Error::Kind::link_lost);
    EXPECT_TRUE((*result)->error().maybe_executed);
    ASSERT_EQ(h.downs.size(), 1u);
    EXPECT_NE(h.downs[0].find("after 4 attempts"), std::string::npos) << h.downs[0];
  } else {
    EXPECT_TRUE(h.session.up());
  }
  const Counters& k = h.session.counters();
  EXPECT_EQ(k.naks, c.naks);
  EXPECT_EQ(k.retransmits, c.retransmits);
  EXPECT_EQ(k.timeouts, c.timeouts);
  EXPECT_EQ(k.crc_errors, c.crc_errors);
  EXPECT_EQ(k.malformed, c.malformed);
  EXPECT_EQ(k.stray_replies, c.stray);
}

using A = Answer;
INSTANTIATE_TEST_SUITE_P(
    Cases, Retransmission,
    ::testing::Values(
        RetryCase{"first_reply", {A::reply}, true, false, 0, 0, 0, 0, 0, 0},
        RetryCase{"err_is_a_final_answer", {A::err}, false, false, 0, 0, 0, 0, 0, 0},
        RetryCase{"nak_then_reply", {A::nak, A::reply}, true, false, 1, 1, 0, 0, 0, 0},
        RetryCase{"nak_with_fields_then_reply", {A::nak_want, A::reply}, true, false, 1, 1, 0, 0, 0, 0},
        RetryCase{"unnumbered_nak_then_reply", {A::nak_unnumbered, A::reply}, true, false, 1, 1, 0, 0, 0, 0},
        RetryCase{"timeout_then_reply", {A::silent, A::reply}, true, false, 0, 1, 1, 0, 0, 0},
        RetryCase{"bad_crc_reply_is_ignored", {A::bad_crc, A::reply}, true, false, 0, 1, 1, 1, 0, 0},
        RetryCase{"garbage_is_ignored", {A::garbage, A::reply}, true, false, 0, 1, 1, 0, 2, 0},
        RetryCase{"stray_reply_is_ignored", {A::stray, A::reply}, true, false, 0, 1, 1, 0, 0, 1},
        RetryCase{"three_retries_then_reply", {A::silent, A::nak, A::silent, A::reply}, true, false, 1, 3, 2, 0, 0, 0},
        RetryCase{"four_timeouts_is_down", {A::silent, A::silent, A::silent, A::silent}, false, true, 0, 3, 4, 0, 0, 0},
        RetryCase{"four_naks_is_down", {A::nak, A::nak, A::nak, A::nak}, false, true, 4, 3, 0, 0, 0, 0},
        RetryCase{"nak_syntax_then_reply", {A::nak_syntax, A::reply}, true, false, 1, 1, 0, 0, 0, 0},
        // An intact frame NAKed for its content fails the same way every time.
        RetryCase{"nak_args_is_a_final_answer", {A::nak_args}, false, false, 1, 0, 0, 0, 0, 0},
        RetryCase{"nak_unknown_is_a_final_answer", {A::nak_unknown}, false, false, 1, 0, 0, 0, 0, 0}),
    [](const auto& p) { return std::string(p.param.name); });

TEST(Session, ErrReplyIsRefusedWithCode) {
  Harness h;
  h.link_up();
  auto* r = h.submit(wire::Command::pulse, {"ph_up", "9999"});
  h.answer("ERR PULSE cap ch=ph_up max=3000");
  ASSERT_TRUE(r->has_value());
  ASSERT_FALSE((*r)->ok());
  EXPECT_EQ((*r)->error().kind, Error::Kind::refused);
  EXPECT_EQ((*r)->error().code, "cap");
  EXPECT_EQ((*r)->error().message, "firmware refused PULSE: cap ch=ph_up max=3000");
}

struct NakCase { const char* reason; const char* message; };
// ctest lists a case by this, not as a dump of its bytes.
void PrintTo(const NakCase& c, std::ostream* os) { *os << c.reason; }

class FinalNak : public ::testing::TestWithParam<NakCase> {};

TEST_P(FinalNak, IsRefusedOnceAndTheLinkStaysUp) {
  Harness h;
  h.link_up();
  const std::size_t before = h.sent.size();
  auto* r = h.submit(wire::Command::pulse, {"ph_up", "689"});
  h.answer(std::string("NAK ") + GetParam().reason);
  ASSERT_TRUE(r->has_value());
  ASSERT_FALSE((*r)->ok());
  EXPECT_EQ((*r)->error().kind, Error::Kind::refused);
  EXPECT_EQ((*r)->error().code, GetParam().reason);
  EXPECT_EQ((*r)->error().message, GetParam().message);
  EXPECT_FALSE((*r)->error().maybe_executed);
  EXPECT_EQ(h.sent.size(), before + 1) << "not retransmitted";
  EXPECT_TRUE(h.session.up());
  EXPECT_EQ(h.closes, 0);
  EXPECT_TRUE(h.downs.empty());
  // The next request goes out as usual.
  auto* next = h.submit(wire::Command::ping);
  ASSERT_EQ(h.last().word, "PING");
  h.answer("OK PING up_ms=5");
  ASSERT_TRUE(next->has_value());
  EXPECT_TRUE((*next)->ok());
}

INSTANTIATE_TEST_SUITE_P(
    Reasons, FinalNak,
    ::testing::Values(NakCase{"args", "firmware rejected PULSE: NAK args (wrong arguments)"},
                      NakCase{"unknown",
                              "firmware rejected PULSE: NAK unknown (command not in this firmware)"}),
    [](const auto& p) { return std::string(p.param.reason); });

TEST(Session, EventsInterleavedWithRepliesByteByByte) {
  Harness h;
  h.link_up();
  auto* r = h.submit(wire::Command::read, {"9"});
  const std::string stream = event("DONE ch=ph_up ms=689 end=timer") +
                             reply(h.last().seq, "OK READ ph=512 tds=NA temp=300 echo_us=1450 n=9") +
                             event("FAILSAFE reason=host_timeout");
  for (char ch : stream) h.feed(std::string(1, ch));
  ASSERT_TRUE(r->has_value() && (*r)->ok());
  auto read = decode_read((*r)->value());
  ASSERT_TRUE(read.ok()) << read.error().message;
  EXPECT_EQ(read->ph_raw, 512);
  EXPECT_EQ(read->tds_raw, std::nullopt);
  EXPECT_EQ(read->echo_us, 1450);
  ASSERT_EQ(h.events.size(), 2u);
  const auto& done = std::get<DoneEvent>(h.events[0]);
  EXPECT_EQ(done.channel, Channel::ph_up);
  EXPECT_EQ(done.pulse_ms, 689);
  EXPECT_EQ(done.end, protocol::PulseEnd::timer);
  EXPECT_EQ(std::get<FailsafeEvent>(h.events[1]).reason, "host_timeout");
}

TEST(Session, StopAndWaitSendsOneFrameAtATime) {
  Harness h;
  h.link_up();
  const std::size_t before = h.sent.size();
  auto* a = h.submit(wire::Command::status);
  auto* b = h.submit(wire::Command::ping);
  ASSERT_EQ(h.sent.size(), before + 1);
  const auto sa = h.last();
  h.answer(test::status_fields());
  ASSERT_EQ(h.sent.size(), before + 2);
  const auto sb = h.last();
  EXPECT_EQ(sb.word, "PING");
  EXPECT_EQ(sb.seq, sa.seq + 1);
  h.answer("OK PING up_ms=7");
  EXPECT_TRUE(a->has_value() && (*a)->ok());
  EXPECT_TRUE(b->has_value() && (*b)->ok());
}

TEST(Session, SequenceNumbersWrapAndSkipZero) {
  Harness h({}, 65535);
  h.link_up();  // HELLO used 65535, STATUS 1
  h.submit(wire::Command::ping);
  EXPECT_EQ(h.last().seq, 2);
  EXPECT_EQ(parse_sent(h.sent[0]).seq, 65535);
}

TEST(Session, HeartbeatPingsWhenIdle) {
  Harness h;
  h.link_up();
  const std::size_t before = h.sent.size();
  h.advance(999ms);
  EXPECT_EQ(h.sent.size(), before);
  h.advance(1ms);
  ASSERT_EQ(h.sent.size(), before + 1);
  EXPECT_EQ(h.last().word, "PING");
  h.answer("OK PING up_ms=2200");
  // Other traffic resets the idle clock.
  h.advance(500ms);
  h.submit(wire::Command::status);
  h.answer(test::status_fields());
  h.advance(999ms);
  EXPECT_EQ(h.last().word, "STATUS");
  h.advance(1ms);
  EXPECT_EQ(h.last().word, "PING");
}

TEST(Session, UnansweredHeartbeatTakesTheLinkDown) {
  Harness h;
  h.link_up();
  h.advance(1000ms + 4 * 250ms);
  EXPECT_FALSE(h.session.up());
  ASSERT_EQ(h.downs.size(), 1u);
  EXPECT_NE(h.downs[0].find("PING"), std::string::npos) << h.downs[0];
}

TEST(Session, NothingIsSentWhileDownAndQueuedRequestsFail) {
  Harness h;
  auto* early = h.submit(wire::Command::pulse, {"ph_up", "100"});
  ASSERT_TRUE(early->has_value());
  EXPECT_EQ((*early)->error().kind, Error::Kind::stopped);  // never started
  h.link_up();
  const std::size_t before = h.sent.size();
  auto* in_flight = h.submit(wire::Command::pulse, {"ph_up", "100"});
  auto* queued = h.submit(wire::Command::pulse, {"ab_mix", "100"});
  h.session.io_error(h.now, "/dev/ttyACM0: Input/output error");
  h.run();
  EXPECT_EQ(h.sent.size(), before + 1);
  ASSERT_TRUE(in_flight->has_value() && queued->has_value());
  EXPECT_EQ((*in_flight)->error().kind, Error::Kind::link_lost);
  EXPECT_TRUE((*in_flight)->error().maybe_executed);
  EXPECT_EQ((*queued)->error().kind, Error::Kind::link_lost);
  EXPECT_FALSE((*queued)->error().maybe_executed);
  auto* late = h.submit(wire::Command::pulse, {"ph_up", "100"});
  ASSERT_TRUE(late->has_value());
  EXPECT_EQ((*late)->error().kind, Error::Kind::not_linked);
  EXPECT_NE((*late)->error().message.find("Input/output error"), std::string::npos);
  // Reconnect: the queued PULSE is NOT replayed.
  h.advance(500ms);
  h.session.opened(h.now);
  h.run();
  h.answer(test::hello_fields());
  h.answer(test::status_fields());
  EXPECT_TRUE(h.session.up());
  EXPECT_EQ(h.session.counters().reconnects, 1);
  for (std::size_t i = before + 1; i < h.sent.size(); ++i) EXPECT_NE(parse_sent(h.sent[i]).word, "PULSE");
  EXPECT_EQ(h.ups.size(), 2u);
  EXPECT_EQ(h.downs.size(), 1u);
}

TEST(Session, OpenFailureReportsEachDistinctReasonOnce) {
  Harness h;
  h.session.start(h.now);
  h.run();
  h.session.open_failed(h.now, "cannot open /dev/ttyACM0: No such file or directory");
  h.run();
  h.advance(500ms);
  h.session.open_failed(h.now, "cannot open /dev/ttyACM0: No such file or directory");
  h.run();
  h.advance(1000ms);
  h.session.open_failed(h.now, "cannot open /dev/ttyACM0: Permission denied");
  h.run();
  ASSERT_EQ(h.downs.size(), 2u);
  EXPECT_EQ(h.closes, 0);
  EXPECT_EQ(h.session.last_error(), "cannot open /dev/ttyACM0: Permission denied");
}

TEST(Session, RebootWhileLinkedRehandshakes) {
  Harness h;
  h.link_up();
  auto* r = h.submit(wire::Command::pulse, {"ph_up", "689"});
  h.feed(event("BOOT fw=hydro-bridge/1.0.0 proto=2 reset=WDT"));
  ASSERT_TRUE(r->has_value());
  EXPECT_EQ((*r)->error().kind, Error::Kind::link_lost);
  ASSERT_EQ(h.downs.size(), 1u);
  EXPECT_EQ(h.downs[0], "firmware rebooted (reset=WDT)");
  EXPECT_EQ(h.last().word, "HELLO");
  EXPECT_EQ(h.closes, 0) << "the port stays open";
  h.answer(test::hello_fields(test::kProto, "WDT"));
  h.answer(test::status_fields());
  EXPECT_TRUE(h.session.up());
  EXPECT_EQ(h.ups.size(), 2u);
}

TEST(Session, StopSendsStopThenCloses) {
  Harness h;
  h.link_up();
  bool done = false;
  h.session.stop(h.now, [&] { done = true; });
  h.run();
  EXPECT_EQ(h.last().word, "STOP");
  EXPECT_FALSE(done);
  auto* refused = h.submit(wire::Command::pulse, {"ph_up", "100"});
  EXPECT_EQ((*refused)->error().kind, Error::Kind::stopped);
  h.answer("OK STOP");
  EXPECT_TRUE(done);
  EXPECT_EQ(h.closes, 1);
  EXPECT_EQ(h.session.state(), Session::State::idle);
  EXPECT_FALSE(h.session.next_deadline().has_value());
}

TEST(Session, StopCompletesEvenIfTheFirmwareIsSilent) {
  Harness h;
  h.link_up();
  bool done = false;
  h.session.stop(h.now, [&] { done = true; });
  h.run();
  h.advance(4 * 250ms);
  EXPECT_TRUE(done);
  EXPECT_EQ(h.closes, 1);
  EXPECT_EQ(h.opens, 1) << "a stopped link does not re-open";
}

TEST(Session, OverlongLineIsCountedAndTheNextLineStillParses) {
  Harness h;
  h.link_up();
  auto* r = h.submit(wire::Command::ping);
  h.feed(std::string(400, 'x') + "\n" + reply(h.last().seq, "OK PING up_ms=1"));
  EXPECT_EQ(h.session.counters().malformed, 1);
  EXPECT_TRUE(r->has_value() && (*r)->ok());
}

}  // namespace
}  // namespace hydro::link
