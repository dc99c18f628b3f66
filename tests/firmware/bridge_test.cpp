// The bridge: boot, HELLO, pulses (timing, caps, interlock, restarts),
// STOP, STATUS, the millis wrap and RESET. Safety under host silence and bad
// input is in bridge_safety_test.cpp, READ in bridge_read_test.cpp.
#include "bridge_rig.hpp"

using namespace hydro::firmware::bridge_test;

namespace {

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
    EXPECT_EQ(lines[0].field("proto"), std::to_string(hp::limits::protocol_version));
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
  EXPECT_EQ(status.number("long_lines"), 1U);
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
