// The bridge's last line of defence: the host-silence failsafe, retransmitted
// frames, corrupted input, and random traffic that must never break a safety
// rule.
#include <random>

#include "bridge_rig.hpp"

using namespace hydro::firmware::bridge_test;

namespace {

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

