#pragma once
// A token bucket: at most `burst` commands at once and `per_s` a second on
// average. Remote commands (MQTT, Blynk) pass one before they run, so a flood
// of them (1,500 queued `set_band`s held the loop for 17.8 s) costs a short
// refusal each instead; each control-socket connection has one too, and
// waits for its next token. Pure: the time comes in.
#include <cstdint>

namespace hydro::app {

class RateLimit {
 public:
  RateLimit(double per_s, double burst) : per_s_(per_s), burst_(burst), tokens_(burst) {}
  // True (and one token taken) when a command may run at mono_ms.
  bool allow(std::int64_t mono_ms);
  // Whole ms from the last allow() until a token is there (0: now).
  [[nodiscard]] std::int64_t ms_until_next() const;
  [[nodiscard]] double per_s() const { return per_s_; }
  [[nodiscard]] double burst() const { return burst_; }

 private:
  double per_s_, burst_, tokens_;
  std::int64_t last_ms_ = 0;
  bool started_ = false;
};

}  // namespace hydro::app
