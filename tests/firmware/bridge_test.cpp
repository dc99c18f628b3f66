// The bridge logic against a virtual board: time only moves when the bridge
// asks the clock or waits on a sensor, so every test is exact and instant.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <deque>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>
#include <string_view>
#include <vector>

#include "hydro/firmware/bridge.h"

namespace hp = hydro::protocol;
namespace hf = hydro::firmware;
using hp::Channel;

namespace {

constexpr uint64_t kAdcConversionUs = 112;  // 13 ADC clocks at 125 kHz, plus overhead
constexpr uint64_t kClockReadUs = 4;        // keeps busy-wait loops moving
// The failsafe's promise (README, PROTOCOL.md), written out rather than taken
// from commands.def so that a changed limit fails here.
constexpr uint32_t kHostTimeoutMs = 5000;

struct RelayEdge {
  uint64_t time_us;
  Channel channel;
  bool on;
};

class FakeHal final : public hf::Hal {
 public:
  uint64_t now_us = 0;
  std::array<std::deque<uint16_t>, 3> adc_queue;  // consumed first
  std::array<uint16_t, 3> adc = {{512, 512, 512}};
  std::deque<uint32_t> echo_queue;  // consumed first; 0 = no echo
  uint32_t echo_us = 5800;          // 100 cm
  std::array<bool, hp::kChannelCount> relay = {};
  std::vector<RelayEdge> edges;
  std::vector<Channel> writes;  // every relay_write, in order
  std::string output;
  uint64_t last_feed_us = 0;
  uint64_t longest_unfed_us = 0;
  int resets = 0;
  hp::ResetCause cause = hp::ResetCause::power;
  uint32_t ping_overhead_us = 0;            // a ping's time beyond its echo (trigger, ISRs)
  uint64_t hang_after_us = UINT64_MAX;      // virtual time at which the bridge counts as hung

  uint32_t millis() override {
    now_us += kClockReadUs;
    if (now_us > hang_after_us) throw std::runtime_error("the bridge never returned");
    return static_cast<uint32_t>(now_us / 1000U);
  }
  uint16_t analog_read(hf::AnalogInput input) override {
    now_us += kAdcConversionUs;
    auto& queue = adc_queue[static_cast<size_t>(input)];
    if (queue.empty()) return adc[static_cast<size_t>(input)];
    const uint16_t value = queue.front();
    queue.pop_front();
    return value;
  }
  uint32_t sonar_echo_us(uint32_t timeout_us) override {
    uint32_t echo = echo_us;
    if (!echo_queue.empty()) {
      echo = echo_queue.front();
      echo_queue.pop_front();
    }
    now_us += (echo == 0 || echo > timeout_us ? timeout_us : echo) + ping_overhead_us;
    return echo > timeout_us ? 0 : echo;
  }
  void relay_write(Channel channel, bool on) override {
    writes.push_back(channel);
    auto& state = relay[static_cast<size_t>(channel)];
    if (state != on) edges.push_back({now_us, channel, on});
    state = on;
  }
  void serial_write(const char* data, size_t size) override { output.append(data, size); }
  void watchdog_feed() override {
    longest_unfed_us = std::max(longest_unfed_us, now_us - last_feed_us);
    last_feed_us = now_us;
  }
  void force_reset() override { ++resets; }
  hp::ResetCause reset_cause() override { return cause; }

  bool any_relay_on() const {
    for (bool on : relay) {
      if (on) return true;
    }
    return false;
  }
};

std::string framed(const std::string& body) {
  char crc[8];
  std::snprintf(crc, sizeof crc, "*%04X", hp::crc16(body.data(), body.size()));
  return body + crc;
}

// One output line and its frame; the frame's tokens point into this Line's
// own text, so a copy parses its copy again.
struct Line {
  std::string text;
  hp::Frame frame;
  hp::ParseStatus status = hp::ParseStatus::bad_syntax;

  Line() = default;
  explicit Line(std::string line) : text(std::move(line)) {
    status = hp::parse_frame(text.data(), text.size(), frame);
  }
  Line(const Line& other) : Line(other.text) {}
  Line& operator=(const Line& other) {
    if (this != &other) {
      text = other.text;
      status = hp::parse_frame(text.data(), text.size(), frame);
    }
    return *this;
  }
  Line(Line&& other) noexcept : Line(other.text) {}
  Line& operator=(Line&& other) noexcept {
    text = other.text;
    status = hp::parse_frame(text.data(), text.size(), frame);
    return *this;
  }
  ~Line() = default;

  std::string word() const { return {frame.word.data, frame.word.size}; }
  std::string arg(size_t i) const {
    return i < frame.argc ? std::string(frame.args[i].data, frame.args[i].size) : "";
  }
  std::string field(const char* key) const {
    hp::Token token;
    return frame.field(key, token) ? std::string(token.data, token.size) : "<absent>";
  }
  uint32_t number(const char* key) const {
    uint32_t value = 0;
    EXPECT_TRUE(frame.field_u32(key, value)) << key << " in " << text;
    return value;
  }
};

class Rig {
 public:
  FakeHal hal;
  hf::Bridge bridge;
  uint16_t next_seq = 1;

  explicit Rig(bool active_low = false, hp::ResetCause cause = hp::ResetCause::power)
      : bridge(hal, active_low) {
    hal.cause = cause;
    bridge.begin();
  }

  // Every line the firmware sent since the last call; each must be a valid frame.
  std::vector<Line> take() {
    std::vector<Line> lines;
    size_t start = 0;
    size_t end;
    while ((end = hal.output.find('\n', start)) != std::string::npos) {
      lines.emplace_back(hal.output.substr(start, end - start));
      start = end + 1;
    }
    EXPECT_EQ(start, hal.output.size()) << "output does not end with a whole line";
    hal.output.clear();
    for (Line& line : lines) {
      EXPECT_LE(line.text.size(), hp::limits::max_line);
      EXPECT_EQ(line.status, hp::ParseStatus::ok) << line.text;
    }
    return lines;
  }

  void feed(const std::string& bytes) {
    for (char c : bytes) bridge.receive(c);
  }

  // Sends a command with a fresh seq and returns the one reply to it
  // (events the command caused are in `events`).
  Line command(const std::string& text, std::vector<Line>* events = nullptr) {
    return command_seq(next_seq++, text, events);
  }
  Line command_seq(uint16_t seq, const std::string& text, std::vector<Line>* events = nullptr) {
    for (Line& earlier : take()) {
      if (events != nullptr) events->push_back(earlier);
    }
    feed(framed(std::to_string(seq) + " " + text) + "\n");
    return single_reply(events);
  }
  Line single_reply(std::vector<Line>* events = nullptr) {
    Line reply;
    int replies = 0;
    for (Line& line : take()) {
      if (line.frame.kind == hp::FrameKind::event) {
        if (events != nullptr) events->push_back(line);
      } else {
        reply = line;
        ++replies;
      }
    }
    EXPECT_EQ(replies, 1);
    return reply;
  }

  // Runs the main loop for `ms` with a host that PINGs every second, as
  // hydrod's polling does, so long pulses outlast the host timeout.
  void run_ms_with_host(uint64_t ms, std::vector<Line>* events) {
    for (; ms > 1000; ms -= 1000) {
      run_ms(1000);
      command("PING", events);
    }
    run_ms(ms);
  }

  // Runs the main loop for `ms` of virtual time.
  void run_ms(uint64_t ms) {
    const uint64_t until = hal.now_us + ms * 1000U;
    while (hal.now_us < until) {
      bridge.poll();
      hal.now_us += 50;  // the rest of a loop() pass
    }
  }
};

TEST(Boot, RelaysOffFirstThenBanner) {
  for (bool active_low : {false, true}) {
    Rig rig(active_low, hp::ResetCause::watchdog);
    ASSERT_GE(rig.hal.writes.size(), hp::kChannelCount);
    EXPECT_TRUE(rig.hal.edges.empty()) << "no relay ever switched on at boot";
    const auto lines = rig.take();
    ASSERT_EQ(lines.size(), 1U);
    EXPECT_EQ(lines[0].frame.kind, hp::FrameKind::event);
    EXPECT_EQ(lines[0].word(), "BOOT");
    EXPECT_EQ(lines[0].field("fw"), hf::kFirmware);
    EXPECT_EQ(lines[0].field("proto"), "1");
    EXPECT_EQ(lines[0].field("reset"), "WDT");
  }
}

TEST(Hello, ReportsTableAndBoard) {
  struct Case {
    bool active_low;
    hp::ResetCause cause;
    const char* relays;
    const char* reset;
  };
  for (const Case& c : {Case{false, hp::ResetCause::power, "high", "POWER"},
                        Case{true, hp::ResetCause::external, "low", "EXT"},
                        Case{false, hp::ResetCause::brown_out, "high", "BOD"},
                        Case{false, hp::ResetCause::jtag, "high", "JTAG"},
                        Case{false, hp::ResetCause::unknown, "high", "UNKNOWN"}}) {
    Rig rig(c.active_low, c.cause);
    const Line reply = rig.command("HELLO");
    EXPECT_EQ(reply.word(), "OK");
    EXPECT_EQ(reply.arg(0), "HELLO");
    EXPECT_EQ(reply.field("fw"), hf::kFirmware);
    EXPECT_EQ(reply.field("board"), "mega2560");
    EXPECT_EQ(reply.number("proto"), hp::limits::protocol_version);
    EXPECT_EQ(reply.number("max_ph_up"), 3000U);
    EXPECT_EQ(reply.number("max_ph_down"), 3000U);
    EXPECT_EQ(reply.number("max_ab_mix"), 8000U);
    EXPECT_EQ(reply.number("max_water"), 120000U);
    EXPECT_EQ(reply.number("timeout"), kHostTimeoutMs);
    EXPECT_EQ(reply.field("reset"), c.reset);
    EXPECT_EQ(reply.field("relays"), c.relays);
  }
}

TEST(Pulse, TimedByTheMcuToTheMillisecond) {
  for (uint8_t i = 0; i < hp::kChannelCount; ++i) {
    const auto channel = static_cast<Channel>(i);
    for (uint32_t ms : {1U, 689U, hp::max_pulse_ms(channel)}) {
      Rig rig;
      const std::string ch = hp::name(channel);
      const Line reply = rig.command("PULSE " + ch + " " + std::to_string(ms));
      ASSERT_EQ(reply.text.substr(0, reply.text.size() - hp::kCrcTail),
                "1 OK PULSE ch=" + ch + " ms=" + std::to_string(ms));
      std::vector<Line> events;
      rig.run_ms_with_host(ms + 50, &events);
      ASSERT_EQ(rig.hal.edges.size(), 2U);
      const double on_ms = static_cast<double>(rig.hal.edges[1].time_us - rig.hal.edges[0].time_us) / 1000.0;
      EXPECT_NEAR(on_ms, ms, 1.0) << ch << " " << ms;
      for (Line& line : rig.take()) events.push_back(line);
      ASSERT_EQ(events.size(), 1U);
      EXPECT_EQ(events[0].word(), "DONE");
      EXPECT_EQ(events[0].field("ch"), ch);
      EXPECT_NEAR(events[0].number("ms"), ms, 1.0);
      EXPECT_EQ(events[0].field("end"), "timer");
    }
  }
}

TEST(Pulse, RefusedNotClamped) {
  struct Case {
    std::string args;
    std::string reply;  // without seq and CRC
  };
  const Case cases[] = {
      {"ph_up 3001", "ERR PULSE cap ch=ph_up max=3000"},
      {"ph_down 3001", "ERR PULSE cap ch=ph_down max=3000"},
      {"ab_mix 8001", "ERR PULSE cap ch=ab_mix max=8000"},
      {"water 120001", "ERR PULSE cap ch=water max=120000"},
      {"water 4294967295", "ERR PULSE cap ch=water max=120000"},
      {"ph_up 0", "ERR PULSE range ch=ph_up"},
      {"acid 10", "ERR PULSE channel"},
      {"PH_UP 10", "ERR PULSE channel"},
  };
  for (const Case& c : cases) {
    Rig rig;
    const Line reply = rig.command("PULSE " + c.args);
    EXPECT_EQ(reply.text.substr(0, reply.text.size() - hp::kCrcTail), "1 " + c.reply);
    rig.run_ms(10);
    EXPECT_TRUE(rig.hal.edges.empty()) << c.args;
  }
}

TEST(Pulse, OneDosingPumpAtATime) {
  Rig rig;
  EXPECT_EQ(rig.command("PULSE ph_up 1000").word(), "OK");
  for (const char* other : {"ph_down", "ab_mix"}) {
    const Line busy = rig.command(std::string("PULSE ") + other + " 100");
    EXPECT_EQ(busy.word(), "ERR");
    EXPECT_EQ(busy.arg(1), "busy");
    EXPECT_FALSE(rig.bridge.relay_on(other == std::string("ab_mix") ? Channel::ab_mix : Channel::ph_down));
  }
  EXPECT_EQ(rig.command("PULSE water 500").word(), "OK") << "water is outside the interlock";
  rig.run_ms(1001);
  EXPECT_FALSE(rig.bridge.relay_on(Channel::ph_up));
  EXPECT_EQ(rig.command("PULSE ab_mix 100").word(), "OK") << "free again once ph_up ended";
}

TEST(Pulse, RepeatOnSameChannelRestartsTimer) {
  Rig rig;
  rig.command("PULSE ph_up 1000");
  rig.run_ms(600);
  rig.command("PULSE ph_up 1000");
  rig.run_ms(900);
  EXPECT_TRUE(rig.bridge.relay_on(Channel::ph_up));
  rig.run_ms(200);
  EXPECT_FALSE(rig.bridge.relay_on(Channel::ph_up));
  const auto events = rig.take();
  ASSERT_EQ(events.size(), 1U);
  EXPECT_NEAR(events[0].number("ms"), 1600.0, 2.0);
  EXPECT_EQ(rig.hal.edges.size(), 2U) << "the relay stayed on across the restart";
}

// The cap bounds how long a relay stays on, not only one PULSE: restarts
// cannot keep a pump running past it.
TEST(Pulse, RestartsCannotStretchAPumpBeyondItsCap) {
  Rig rig;
  EXPECT_EQ(rig.command("PULSE ph_up 3000").word(), "OK");
  rig.run_ms(2000);
  const Line refused = rig.command("PULSE ph_up 1500");
  EXPECT_EQ(refused.word(), "ERR");
  EXPECT_EQ(refused.arg(1), "cap");
  EXPECT_NEAR(refused.number("max"), 1000.0, 2.0) << "what may still be added now";
  EXPECT_EQ(rig.command("PULSE ph_up 990").word(), "OK");
  rig.run_ms(3000);
  ASSERT_EQ(rig.hal.edges.size(), 2U);
  EXPECT_LE(rig.hal.edges[1].time_us - rig.hal.edges[0].time_us, 3000U * 1000U);
}

// A host that keeps restarting a pulse (half the cap, every quarter of the
// cap) for twice the cap: the relay may stay on for the cap, never longer.
// The restarts that would stretch it are refused; once the relay went off, a
// new pulse starts a new on-time.
TEST(Pulse, RepeatedRestartsNeverKeepARelayOnPastItsCap) {
  for (uint8_t i = 0; i < hp::kChannelCount; ++i) {
    const auto channel = static_cast<Channel>(i);
    const std::string ch = hp::name(channel);
    SCOPED_TRACE(ch);
    const uint32_t cap = hp::max_pulse_ms(channel);
    Rig rig;
    std::vector<Line> events;
    int refused = 0;
    for (int restart = 0; restart < 8; ++restart) {
      const Line reply = rig.command("PULSE " + ch + " " + std::to_string(cap / 2), &events);
      if (reply.word() == "ERR") {
        EXPECT_EQ(reply.arg(1), "cap") << reply.text;
        ++refused;
      }
      rig.run_ms_with_host(cap / 4, &events);
    }
    rig.run_ms_with_host(cap, &events);
    for (Line& line : rig.take()) events.push_back(line);
    EXPECT_GE(refused, 2) << "restarts that would pass the cap were accepted";
    ASSERT_FALSE(rig.hal.edges.empty());
    ASSERT_EQ(rig.hal.edges.size() % 2, 0U) << "the relay is still on";
    for (size_t e = 0; e + 1 < rig.hal.edges.size(); e += 2) {
      const uint64_t on_us = rig.hal.edges[e + 1].time_us - rig.hal.edges[e].time_us;
      EXPECT_LE(on_us, (cap + 1U) * 1000U) << "relay on for " << on_us / 1000U << " ms";
    }
    for (const Line& event : events) {
      if (event.word() == "DONE") {
        EXPECT_LE(event.number("ms"), cap + 1U) << event.text;
      }
    }
  }
}

TEST(Stop, AllOffWithDoneEvents) {
  Rig rig;
  rig.command("PULSE ph_down 2000");
  rig.command("PULSE water 60000");
  rig.run_ms(100);
  std::vector<Line> events;
  const Line reply = rig.command("STOP", &events);
  EXPECT_EQ(reply.arg(0), "STOP");
  EXPECT_FALSE(rig.hal.any_relay_on());
  ASSERT_EQ(events.size(), 2U);
  for (const Line& event : events) EXPECT_EQ(event.field("end"), "stop");
}

TEST(Failsafe, HostSilenceTurnsAllOffAndLatchesUntilClear) {
  Rig rig;
  rig.command("PULSE water 120000");
  rig.command("PULSE ab_mix 8000");
  rig.run_ms(kHostTimeoutMs - 10);
  EXPECT_TRUE(rig.hal.any_relay_on());
  EXPECT_FALSE(rig.bridge.failsafe());
  rig.run_ms(20);
  EXPECT_FALSE(rig.hal.any_relay_on());
  EXPECT_TRUE(rig.bridge.failsafe());
  const uint64_t off_at_us = rig.hal.edges.back().time_us;
  EXPECT_LE(off_at_us, (kHostTimeoutMs + 2) * 1000U);

  const auto events = rig.take();
  ASSERT_EQ(events.size(), 3U);
  EXPECT_EQ(events[0].field("end"), "failsafe");
  EXPECT_EQ(events[1].field("end"), "failsafe");
  EXPECT_EQ(events[2].word(), "FAILSAFE");
  EXPECT_EQ(events[2].field("reason"), "host_timeout");

  rig.run_ms(20000);
  EXPECT_TRUE(rig.take().empty()) << "one FAILSAFE event, not one per timeout";
  EXPECT_EQ(rig.command("STATUS").number("failsafe"), 1U);
  const Line refused = rig.command("PULSE ph_up 100");
  EXPECT_EQ(refused.word(), "ERR");
  EXPECT_EQ(refused.arg(1), "failsafe");
  EXPECT_EQ(rig.command("HELLO").word(), "OK");
  EXPECT_EQ(rig.command("STATUS").number("failsafe"), 1U) << "only CLEAR leaves the failsafe";
  EXPECT_EQ(rig.command("CLEAR").word(), "OK");
  EXPECT_EQ(rig.command("STATUS").number("failsafe"), 0U);
  EXPECT_EQ(rig.command("PULSE ph_up 100").word(), "OK");
}

TEST(Failsafe, ValidFramesKeepItAwayGarbageDoesNot) {
  Rig rig;
  rig.command("PULSE water 120000");
  for (int i = 0; i < 10; ++i) {
    rig.run_ms(hp::limits::host_timeout_ms / 2);
    rig.command("PING");
  }
  EXPECT_FALSE(rig.bridge.failsafe());
  for (int i = 0; i < 10; ++i) {
    rig.run_ms(hp::limits::host_timeout_ms / 4);
    rig.feed("9 PING*0000\n");     // bad CRC
    rig.feed(framed("10 NOPE") + "\n");  // unknown command
  }
  EXPECT_TRUE(rig.bridge.failsafe());
  EXPECT_FALSE(rig.hal.any_relay_on());
}

TEST(Failsafe, NotArmedBeforeTheFirstHostFrame) {
  Rig rig;
  rig.run_ms(3 * hp::limits::host_timeout_ms);
  EXPECT_FALSE(rig.bridge.failsafe());
  rig.take();
  rig.command("PING");
  rig.run_ms(hp::limits::host_timeout_ms + 5);
  EXPECT_TRUE(rig.bridge.failsafe());
}

TEST(Duplicate, RepeatedSeqIsAnsweredNotExecuted) {
  Rig rig;
  const Line first = rig.command_seq(42, "PULSE ph_up 1000");
  rig.run_ms(300);
  const Line again = rig.command_seq(42, "PULSE ph_up 1000");
  EXPECT_EQ(again.text, first.text) << "the stored reply, byte for byte";
  rig.run_ms(2000);
  ASSERT_EQ(rig.hal.edges.size(), 2U);
  EXPECT_NEAR(static_cast<double>(rig.hal.edges[1].time_us - rig.hal.edges[0].time_us) / 1000.0, 1000.0, 1.0)
      << "the dose was not doubled or extended";
  // Also after the pulse ended, and whatever the repeated line says.
  EXPECT_EQ(rig.command_seq(42, "PULSE ph_up 1000").text, first.text);
  EXPECT_EQ(rig.command_seq(42, "STOP").text, first.text);
  rig.run_ms(2000);
  EXPECT_EQ(rig.hal.edges.size(), 2U);
  EXPECT_EQ(rig.command_seq(43, "STATUS").number("dup"), 3U);
  // The next seq executes again.
  EXPECT_EQ(rig.command_seq(44, "PULSE ph_up 10").word(), "OK");
}

TEST(Duplicate, ErrRepliesAreRememberedNaksAreNot) {
  Rig rig;
  const Line err = rig.command_seq(5, "PULSE ph_up 5000");
  EXPECT_EQ(rig.command_seq(5, "PULSE ph_up 100").text, err.text);
  EXPECT_FALSE(rig.bridge.relay_on(Channel::ph_up));

  const Line nak = rig.command_seq(6, "PULSE ph_up");
  EXPECT_EQ(nak.word(), "NAK");
  EXPECT_EQ(rig.command_seq(6, "PULSE ph_up 100").word(), "OK") << "a NAKed seq may be retried";
}

TEST(Duplicate, HelloResetsTheMemory) {
  Rig rig;
  rig.command_seq(1, "PULSE ph_up 10");
  rig.run_ms(20);
  EXPECT_EQ(rig.command_seq(1, "HELLO").arg(0), "HELLO") << "HELLO always executes";
  EXPECT_EQ(rig.command_seq(1, "HELLO").arg(0), "HELLO");
  EXPECT_EQ(rig.command_seq(2, "PULSE ph_up 10").word(), "OK");
}

TEST(Corruption, NothingExecutesAndNakTellsWhy) {
  struct Case {
    const char* name;
    std::string bytes;
    std::string reply;  // without CRC
  };
  std::string flipped = framed("7 PULSE ph_up 900");
  flipped[14] = '8';  // "988": one digit changed in transit
  const std::string good = framed("7 PULSE ph_up 900");
  char want[16];
  std::snprintf(want, sizeof want, "%04X", hp::crc16(flipped.data(), flipped.size() - hp::kCrcTail));
  const Case cases[] = {
      {"crc", flipped + "\n", std::string("7 NAK crc want=") + want},
      {"crc_seq_unreadable", "x PULSE ph_up 900*1234\n", "? NAK crc want=" + [] {
         char w[8];
         std::snprintf(w, sizeof w, "%04X", hp::crc16("x PULSE ph_up 900", 17));
         return std::string(w);
       }()},
      {"no_crc", "7 PULSE ph_up 900\n", "? NAK syntax"},
      {"truncated", good.substr(0, good.size() - 2) + "\n", "? NAK syntax"},
      {"double_space", framed("7 PULSE  ph_up 900") + "\n", "7 NAK syntax"},
      {"event_to_mcu", framed("! PULSE ph_up 900") + "\n", "? NAK syntax"},
      {"unknown", framed("7 DOSE ph_up 900") + "\n", "7 NAK unknown"},
      {"lower_case", framed("7 pulse ph_up 900") + "\n", "7 NAK unknown"},
      {"missing_arg", framed("7 PULSE ph_up") + "\n", "7 NAK args"},
      {"extra_arg", framed("7 PULSE ph_up 900 1") + "\n", "7 NAK args"},
      {"not_a_number", framed("7 PULSE ph_up 9e2") + "\n", "7 NAK args"},
      {"negative", framed("7 PULSE ph_up -900") + "\n", "7 NAK args"},
      {"read_arg", framed("7 READ many") + "\n", "7 NAK args"},
      {"stop_arg", framed("7 STOP now") + "\n", "7 NAK args"},
      {"long", std::string(300, 'A') + "\n", "? NAK long"},
  };
  for (const Case& c : cases) {
    Rig rig;
    rig.take();
    rig.feed(c.bytes);
    const auto lines = rig.take();
    ASSERT_EQ(lines.size(), 1U) << c.name;
    EXPECT_EQ(lines[0].text.substr(0, lines[0].text.size() - hp::kCrcTail), c.reply) << c.name;
    rig.run_ms(1000);
    EXPECT_TRUE(rig.hal.edges.empty()) << c.name;
    // The retransmission of the intact frame is executed.
    rig.feed(good + "\n");
    EXPECT_EQ(rig.single_reply().word(), "OK") << c.name;
  }
}

TEST(Status, CountersAndRemainingTime) {
  Rig rig;
  rig.feed("1 PING*0000\n");                  // crc
  rig.feed(std::string(500, 'x') + "\n");     // long
  rig.feed(framed("1 NOPE") + "\n");           // unknown
  rig.command_seq(3, "PULSE ab_mix 5000");
  rig.command_seq(3, "PULSE ab_mix 5000");    // dup
  rig.run_ms(1000);
  const Line status = rig.command_seq(4, "STATUS");
  EXPECT_EQ(status.number("crc_err"), 1U);
  EXPECT_EQ(status.number("rx_ovf"), 1U);
  EXPECT_EQ(status.number("nak"), 3U);
  EXPECT_EQ(status.number("dup"), 1U);
  EXPECT_NEAR(status.number("ab_mix"), 4000.0, 2.0);
  EXPECT_EQ(status.number("ph_up"), 0U);
  EXPECT_EQ(status.number("water"), 0U);
  EXPECT_EQ(status.number("failsafe"), 0U);
  EXPECT_NEAR(status.number("up_ms"), static_cast<double>(rig.hal.now_us) / 1000.0, 1.0);
  const Line ping = rig.command("PING");
  EXPECT_NEAR(ping.number("up_ms"), static_cast<double>(rig.hal.now_us) / 1000.0, 1.0);
}

// The longest replies still fit a line, even with a 10-digit uptime.
TEST(Status, LongestRepliesFit) {
  Rig rig;
  rig.hal.now_us = 4294967000ULL * 1000U;
  rig.command_seq(65535, "PULSE water 120000");
  const Line status = rig.command_seq(65534, "STATUS");
  EXPECT_EQ(status.arg(0), "STATUS");
  EXPECT_EQ(rig.command_seq(65533, "HELLO").arg(0), "HELLO");
}

TEST(Clock, PulsesSurviveMillisWrap) {
  Rig rig;
  rig.hal.now_us = (4294967296ULL - 300U) * 1000U;  // 300 ms before millis() wraps
  rig.command("PULSE ph_up 1000");
  rig.run_ms(999);
  EXPECT_TRUE(rig.bridge.relay_on(Channel::ph_up));
  rig.run_ms(2);
  EXPECT_FALSE(rig.bridge.relay_on(Channel::ph_up));
}

uint16_t c(int v) { return static_cast<uint16_t>(v); }

TEST(Read, MedianAndRails) {
  struct Case {
    const char* name;
    std::array<uint16_t, 3> adc;
    std::string ph, tds, temp;
  };
  const Case cases[] = {
      {"mid", {c(512), c(300), c(700)}, "512", "300", "700"},
      {"edges_valid", {c(3), c(1020), c(100)}, "3", "1020", "100"},
      {"low_rail", {c(2), c(0), c(1)}, "NA", "NA", "NA"},
      {"high_rail", {c(1021), c(1023), c(1022)}, "NA", "NA", "NA"},
  };
  for (const Case& k : cases) {
    Rig rig;
    rig.hal.adc = k.adc;
    const Line reply = rig.command("READ");
    EXPECT_EQ(reply.word(), "OK") << k.name;
    EXPECT_EQ(reply.field("ph"), k.ph) << k.name;
    EXPECT_EQ(reply.field("tds"), k.tds) << k.name;
    EXPECT_EQ(reply.field("temp"), k.temp) << k.name;
    EXPECT_EQ(reply.number("n"), hp::limits::read_samples_default) << k.name;
  }
}

TEST(Read, MedianRejectsSpikes) {
  Rig rig;
  // 5 samples of pH with two wild spikes; a probe unplugged for a sample or two.
  rig.hal.adc_queue[0] = {c(1023), c(500), c(0), c(502), c(501)};
  rig.hal.adc_queue[1] = {c(0), c(0), c(0), c(400), c(401)};  // mostly at the rail
  const Line reply = rig.command("READ 5");
  EXPECT_EQ(reply.field("ph"), "501");
  EXPECT_EQ(reply.field("tds"), "NA");
  EXPECT_EQ(reply.number("n"), 5U);
}

TEST(Read, SampleCountLimits) {
  struct Case {
    std::string arg;
    std::string word;
  };
  for (const Case& k : {Case{"1", "OK"}, Case{"15", "OK"}, Case{"0", "ERR"}, Case{"16", "ERR"},
                        Case{"4294967295", "ERR"}}) {
    Rig rig;
    const Line reply = rig.command("READ " + k.arg);
    EXPECT_EQ(reply.word(), k.word) << k.arg;
    if (k.word == "ERR") {
      EXPECT_EQ(reply.text.substr(0, reply.text.size() - hp::kCrcTail), "1 ERR READ range min=1 max=15");
    }
  }
}

TEST(Read, SonarNeedsAMajorityOfEchoes) {
  struct Case {
    std::deque<uint32_t> echoes;
    std::string expected;
  };
  const Case cases[] = {
      {{5800, 5810, 5790}, "5800"},
      {{5800, 0, 9000}, "5800"},   // two of three: the lower
      {{0, 5800, 0}, "NA"},        // one stray echo is not a level
      {{0, 0, 0}, "NA"},
      {{30000, 30000, 5800}, "NA"},  // beyond the timeout counts as none
      {{23200, 23300, 23250}, "23250"},
  };
  for (const Case& k : cases) {
    Rig rig;
    rig.hal.echo_queue = k.echoes;
    EXPECT_EQ(rig.command("READ 1").field("echo_us"), k.expected);
  }
}

// A READ with no sonar echo blocks ~100 ms; pulses still end on time and the
// watchdog is fed all along.
TEST(Read, DoesNotDelayPulsesOrStarveTheWatchdog) {
  for (uint32_t ms : {5U, 20U, 26U, 40U, 60U, 85U}) {
    Rig rig;
    rig.hal.echo_us = 0;
    rig.command("PULSE ph_down " + std::to_string(ms));
    const uint64_t on_us = rig.hal.edges.back().time_us;
    rig.command("READ 15");
    rig.run_ms(200);
    ASSERT_EQ(rig.hal.edges.size(), 2U);
    EXPECT_NEAR(static_cast<double>(rig.hal.edges[1].time_us - on_us) / 1000.0, ms, 1.0) << ms;
    EXPECT_LT(rig.hal.longest_unfed_us, 40000U) << ms;
  }
}

// A ping that overruns the 30 ms ping period (pulseIn's timeout plus ISRs)
// must not turn the wait before the next ping into a 49-day one.
TEST(Read, SlowPingDoesNotHangTheBridge) {
  Rig rig;
  rig.hal.echo_us = 0;
  rig.hal.ping_overhead_us = 6000;  // 25 ms timeout + 6 ms
  rig.hal.hang_after_us = rig.hal.now_us + 1000000U;
  EXPECT_EQ(rig.command("READ 1").field("echo_us"), "NA");
}

TEST(Read, TakesBoundedTime) {
  Rig rig;
  rig.hal.echo_us = 0;
  const uint64_t start = rig.hal.now_us;
  rig.command("READ 15");
  EXPECT_LT(rig.hal.now_us - start, 130000U);
}

TEST(Reset, RepliesStopsThenResets) {
  Rig rig;
  rig.command("PULSE ab_mix 3000");
  std::vector<Line> events;
  const Line reply = rig.command("RESET", &events);
  EXPECT_EQ(reply.arg(0), "RESET");
  EXPECT_EQ(rig.hal.resets, 1);
  EXPECT_FALSE(rig.hal.any_relay_on());
  ASSERT_EQ(events.size(), 1U);
  EXPECT_EQ(events[0].field("end"), "stop");
}

}  // namespace

namespace {

// Random traffic for the property test: intact frames of every command with
// random arguments, resent frames, corrupted and truncated ones, raw noise.
std::string random_command(std::mt19937& rng) {
  static const char* const kCommands[] = {"HELLO", "READ", "PULSE", "STOP", "STATUS",
                                          "CLEAR", "PING",  "RESET", "NOPE"};
  static const char* const kChannels[] = {"ph_up", "ph_down", "ab_mix", "water", "acid"};
  auto pick = [&rng](uint32_t n) { return std::uniform_int_distribution<uint32_t>(0, n - 1)(rng); };
  // PULSE is the command that can hurt: half of all frames.
  std::string text = pick(2) == 0 ? "PULSE" : kCommands[pick(9)];
  if (text == "PULSE") {
    const auto channel = static_cast<Channel>(pick(hp::kChannelCount));
    const uint32_t cap = hp::max_pulse_ms(channel);
    const uint32_t ms = pick(8) == 0 ? pick(UINT32_MAX) : pick(cap + cap / 4 + 1);
    text += std::string(" ") + (pick(10) == 0 ? kChannels[4] : hp::name(channel)) + " " +
            std::to_string(ms);
  } else if (text == "READ" && pick(2) == 0) {
    text += " " + std::to_string(pick(20));
  }
  return text;
}

}  // namespace

// Whatever arrives, in any order and at any time: at most one dosing pump on,
// no relay on past its PULSE's end or its cap, every relay off once the host
// has been silent for the timeout, a resent frame changes nothing, and every
// line out is a valid frame (checked by take()). Bounded: fixed seeds and
// step counts, virtual time.
TEST(Property, RandomTrafficNeverBreaksTheSafetyRules) {
  constexpr int kSeeds = 40;
  constexpr int kSteps = 300;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    std::mt19937 rng(static_cast<uint32_t>(seed));
    auto pick = [&rng](uint32_t n) { return std::uniform_int_distribution<uint32_t>(0, n - 1)(rng); };
    Rig rig;
    rig.take();
    rig.hal.ping_overhead_us = pick(4) == 0 ? pick(8000) : 0;
    std::array<uint64_t, hp::kChannelCount> on_since_us{};
    std::array<uint64_t, hp::kChannelCount> end_us{};  // latest end an accepted PULSE allows
    std::string last_intact;
    uint64_t host_seen_us = 0;
    bool host_seen = false;

    auto check = [&](const char* after) {
      int dosing_on = 0;
      for (uint8_t i = 0; i < hp::kChannelCount; ++i) {
        const auto channel = static_cast<Channel>(i);
        const bool on = rig.hal.relay[i];
        ASSERT_EQ(on, rig.bridge.relay_on(channel)) << "seed " << seed << " after " << after;
        if (!on) continue;
        if (hp::is_dosing(channel)) ++dosing_on;
        ASSERT_LE(rig.hal.now_us, end_us[i] + 1000U) << hp::name(channel) << " on past its PULSE, seed " << seed;
        ASSERT_LE(rig.hal.now_us - on_since_us[i], (hp::max_pulse_ms(channel) + 1U) * 1000U)
            << hp::name(channel) << " on past its cap, seed " << seed;
        ASSERT_TRUE(host_seen);
        ASSERT_LE(rig.hal.now_us - host_seen_us, (hp::limits::host_timeout_ms + 1U) * 1000U)
            << "relay on after host silence, seed " << seed;
      }
      ASSERT_LE(dosing_on, 1) << "two dosing pumps on, seed " << seed << " after " << after;
    };
    // Relay edges since `from`: record when each relay came on.
    auto note_edges = [&](size_t from) {
      for (size_t e = from; e < rig.hal.edges.size(); ++e) {
        if (rig.hal.edges[e].on) on_since_us[static_cast<size_t>(rig.hal.edges[e].channel)] = rig.hal.edges[e].time_us;
      }
    };

    for (int step = 0; step < kSteps; ++step) {
      rig.hal.hang_after_us = rig.hal.now_us + 20000000U;  // no step takes 20 s
      const size_t edges_before = rig.hal.edges.size();
      const uint64_t before_us = rig.hal.now_us;
      std::string bytes;
      bool intact = false;
      bool resend = false;
      switch (pick(6)) {
        case 0: case 1: {  // an intact frame with a fresh seq
          bytes = framed(std::to_string(1 + pick(65535)) + " " + random_command(rng));
          intact = true;
          break;
        }
        case 2:  // the last intact frame again (a retransmission)
          bytes = last_intact;
          intact = resend = !bytes.empty();
          break;
        case 3: {  // a corrupted or truncated frame
          bytes = framed(std::to_string(1 + pick(65535)) + " " + random_command(rng));
          if (pick(2) == 0) {
            bytes[pick(static_cast<uint32_t>(bytes.size()))] ^= static_cast<char>(1U << pick(7));
          } else {
            bytes.resize(pick(static_cast<uint32_t>(bytes.size())));
          }
          break;
        }
        case 4: {  // noise, sometimes long
          const uint32_t n = pick(8) == 0 ? 200 + pick(300) : pick(40);
          for (uint32_t i = 0; i < n; ++i) bytes += static_cast<char>(pick(256));
          break;
        }
        default: {  // time passes, sometimes past the host timeout
          const uint64_t ms = pick(10) == 0 ? pick(7000) : pick(300);
          const uint64_t until = rig.hal.now_us + ms * 1000U;
          while (rig.hal.now_us < until) {
            rig.hal.now_us += 50U + pick(1500);
            rig.bridge.poll();
            ASSERT_NO_FATAL_FAILURE(note_edges(edges_before));
            ASSERT_NO_FATAL_FAILURE(check("poll"));
          }
          continue;
        }
      }
      rig.hal.adc = {{static_cast<uint16_t>(pick(1024)), static_cast<uint16_t>(pick(1024)),
                      static_cast<uint16_t>(pick(1024))}};
      rig.hal.echo_us = pick(4) == 0 ? 0 : pick(30000);
      // An intact frame starts on a line boundary whatever noise came before.
      rig.feed((intact ? "\n" : "") + bytes + (!intact && pick(8) == 0 ? "" : "\n"));
      const std::vector<Line> out = rig.take();
      const bool replied_ok_or_err = std::any_of(out.begin(), out.end(), [](const Line& l) {
        return l.frame.kind == hp::FrameKind::numbered && (l.word() == "OK" || l.word() == "ERR");
      });
      if (intact && replied_ok_or_err) {
        host_seen = true;
        host_seen_us = before_us;
      }
      note_edges(edges_before);
      for (const Line& line : out) {
        if (line.word() == "OK" && line.arg(0) == "PULSE" && !resend) {
          Channel channel;
          ASSERT_TRUE(hp::find_channel(hp::Token{line.field("ch").data(), static_cast<uint8_t>(line.field("ch").size())}, channel));
          end_us[static_cast<size_t>(channel)] = rig.hal.now_us + line.number("ms") * 1000U;
        }
      }
      if (resend) {
        for (size_t e = edges_before; e < rig.hal.edges.size(); ++e) {
          ASSERT_FALSE(rig.hal.edges[e].on) << "a resent frame switched a relay on, seed " << seed;
        }
      }
      if (intact && !resend && replied_ok_or_err) last_intact = bytes;
      ASSERT_NO_FATAL_FAILURE(check(bytes.c_str()));
    }
  }
}
