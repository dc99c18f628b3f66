// READ: medians, rails, sonar majority, and a READ never delaying a pulse's
// end or starving the watchdog.
#include "bridge_rig.hpp"

using namespace hydro::firmware::bridge_test;

namespace {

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

}  // namespace
