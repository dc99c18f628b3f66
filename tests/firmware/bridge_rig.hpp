#pragma once
// The bridge logic against a virtual board: time only moves when the bridge
// asks the clock or waits on a sensor, so every test is exact and instant.
// FakeHal is the board, Rig a host speaking the protocol to the bridge.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <deque>
#include <stdexcept>
#include <string>
#include <utility>
#include <string_view>
#include <vector>

#include "hydro/firmware/bridge.h"

namespace hydro::firmware::bridge_test {

namespace hp = hydro::protocol;
namespace hf = hydro::firmware;
using hp::Channel;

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

inline std::string framed(const std::string& body) {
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

}  // namespace hydro::firmware::bridge_test
