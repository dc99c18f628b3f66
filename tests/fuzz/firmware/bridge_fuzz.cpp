// The firmware's side (firmware-bridge/firmware Bridge) on a virtual board:
// fuzzed host lines in, and after every step the safety rules of
// PROTOCOL.md must hold: one dosing pump at a time, no relay on longer than
// its channel's cap, all relays off once the host has been silent for the
// host timeout, the watchdog fed, and every output line a valid frame.
// Input: lines as in fuzz_input.hpp; a line "#N" waits N ms (host silent).
#include <algorithm>
#include <array>
#include <charconv>
#include <optional>
#include <string>

#include "protocol_input.hpp"
#include "hydro/firmware/bridge.h"

namespace hp = hydro::protocol;
namespace hf = hydro::firmware;
using hp::Channel;

namespace {

// Time only moves when the bridge looks at the clock or waits on a sensor.
constexpr std::uint64_t kClockReadUs = 500;
constexpr std::uint64_t kAdcUs = 112;
// Pulses end in the main loop, so a relay may stay on a little past its end.
constexpr std::uint64_t kSlackUs = 120'000;
constexpr std::uint64_t kMaxVirtualUs = 300ULL * 1000 * 1000;  // per input

class Board final : public hf::Hal {
 public:
  std::uint64_t now_us = 0;
  std::uint64_t clock_base_ms = 0;  // millis() starts here (wraps at 2^32)
  std::uint32_t lcg = 1;            // sensor noise, deterministic per input
  std::array<bool, hp::kChannelCount> relay{};
  std::array<std::uint64_t, hp::kChannelCount> on_since_us{};
  std::string output;
  std::uint64_t last_feed_us = 0;
  bool reset_requested = false;

  std::uint32_t millis() override {
    now_us += kClockReadUs;
    return static_cast<std::uint32_t>(clock_base_ms + now_us / 1000U);
  }
  std::uint16_t analog_read(hf::AnalogInput) override {
    now_us += kAdcUs;
    return static_cast<std::uint16_t>(next() % 1024U);
  }
  std::uint32_t sonar_echo_us(std::uint32_t timeout_us) override {
    const std::uint32_t r = next();
    const std::uint32_t echo = r % 4 == 0 ? 0U : r % (timeout_us + 2000U);
    now_us += echo == 0 || echo > timeout_us ? timeout_us : echo;
    return echo > timeout_us ? 0U : echo;
  }
  void relay_write(Channel channel, bool on) override {
    const auto i = static_cast<std::size_t>(channel);
    if (on && !relay[i]) on_since_us[i] = now_us;
    relay[i] = on;
    int dosing_on = 0;
    for (std::uint8_t c = 0; c < hp::kChannelCount; ++c)
      if (relay[c] && hp::is_dosing(static_cast<Channel>(c))) ++dosing_on;
    HYDRO_FUZZ_CHECK(dosing_on <= 1, "%d dosing relays on at once", dosing_on);
  }
  void serial_write(const char* data, std::size_t size) override { output.append(data, size); }
  void watchdog_feed() override {
    // The MCU's watchdog is 1 s (avr/hydro-bridge.ino).
    HYDRO_FUZZ_CHECK(now_us - last_feed_us < 1'000'000, "watchdog unfed for %llu us",
                     static_cast<unsigned long long>(now_us - last_feed_us));
    last_feed_us = now_us;
  }
  void force_reset() override { reset_requested = true; }
  hp::ResetCause reset_cause() override { return hp::ResetCause::power; }

  std::uint32_t next() {
    lcg = lcg * 1664525U + 1013904223U;
    return lcg >> 8;
  }
  bool any_on() const { return std::any_of(relay.begin(), relay.end(), [](bool b) { return b; }); }
};

struct Rig {
  Board board;
  std::optional<hf::Bridge> bridge;
  std::uint64_t last_rx_us = 0;
  bool host_spoke = false;

  void boot(bool active_low) {
    bridge.emplace(board, active_low);
    bridge->begin();
    board.last_feed_us = board.now_us;
    host_spoke = false;
    HYDRO_FUZZ_CHECK(!board.any_on(), "a relay is on after boot");
  }

  // The invariants that hold between any two calls into the bridge.
  void check(bool active_low) {
    for (std::uint8_t c = 0; c < hp::kChannelCount; ++c) {
      if (!board.relay[c]) continue;
      const std::uint64_t on_us = board.now_us - board.on_since_us[c];
      const std::uint64_t cap_us = hp::max_pulse_ms(static_cast<Channel>(c)) * 1000ULL;
      HYDRO_FUZZ_CHECK(on_us <= cap_us + kSlackUs, "%s on for %llu us, cap %llu",
                       hp::name(static_cast<Channel>(c)), static_cast<unsigned long long>(on_us),
                       static_cast<unsigned long long>(cap_us));
      HYDRO_FUZZ_CHECK(host_spoke && board.now_us - last_rx_us <=
                                         hp::limits::host_timeout_ms * 1000ULL + kSlackUs,
                       "%s on with the host silent", hp::name(static_cast<Channel>(c)));
      HYDRO_FUZZ_CHECK(bridge->relay_on(static_cast<Channel>(c)), "relay on the bridge thinks off");
    }
    check_output();
    if (board.reset_requested) {
      board.reset_requested = false;
      boot(active_low);  // the MCU reboots through its watchdog
    }
  }

  void check_output() {
    std::size_t start = 0, nl;
    while ((nl = board.output.find('\n', start)) != std::string::npos) {
      const std::string line = board.output.substr(start, nl - start);
      hp::Frame frame;
      HYDRO_FUZZ_CHECK(line.size() <= hp::limits::max_line, "output line of %zu bytes", line.size());
      HYDRO_FUZZ_CHECK(hp::parse_frame(line.data(), line.size(), frame) == hp::ParseStatus::ok,
                       "the firmware sent an invalid frame: %s", line.c_str());
      start = nl + 1;
    }
    HYDRO_FUZZ_CHECK(start == board.output.size(), "output ends inside a line");
    board.output.clear();
  }

  void wait(std::uint64_t ms, bool active_low) {
    const std::uint64_t end = board.now_us + ms * 1000;
    while (board.now_us < end) {
      board.now_us += std::min<std::uint64_t>(50'000, end - board.now_us);
      bridge->poll();
      check(active_low);
    }
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto in = hydro::fuzz::split_mode(hydro::fuzz::as_text(data, size));
  Rig rig;
  const bool active_low = size % 2 == 1;
  // Half the inputs start 30 s before millis() wraps around.
  rig.board.clock_base_ms = size % 4 < 2 ? 0 : 0xFFFFFFFFULL - 30'000;
  rig.board.lcg = static_cast<std::uint32_t>(size) * 2654435761U;
  rig.boot(active_low);
  hydro::fuzz::for_each_line(in.body, [&](std::string_view line) {
    if (rig.board.now_us > kMaxVirtualUs) return;
    if (line.size() > 1 && line[0] == '#') {
      std::uint32_t ms = 0;
      std::from_chars(line.data() + 1, line.data() + line.size(), ms);
      rig.wait(std::min<std::uint32_t>(ms, 30'000), active_low);
      return;
    }
    rig.host_spoke = true;
    for (char c : hydro::fuzz::seal(line, in.raw)) {
      rig.last_rx_us = rig.board.now_us;
      rig.bridge->receive(c);
      rig.check(active_low);
    }
    rig.bridge->poll();
    rig.check(active_low);
  });
  rig.wait(hp::limits::host_timeout_ms + 200, active_low);
  HYDRO_FUZZ_CHECK(!rig.board.any_on(), "a relay is still on after the host timeout");
  return 0;
}
