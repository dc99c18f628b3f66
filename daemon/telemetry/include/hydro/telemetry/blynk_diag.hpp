#pragma once
// Blynk's `downlink/diag`: the server tells the device what it does wrong
// (publishing too often, unknown datastreams, ...). Meant for the person
// running the device, so hydrod logs it, but a server (or someone holding the
// token) can send any number of any size: each message is cut to a bounded
// line and the lines are rate-limited. Pure: payload and clock in, verdict out.
#include <cstdint>
#include <string>
#include <string_view>

namespace hydro::telemetry {

inline constexpr std::size_t kMaxDiagTextChars = 200;
inline constexpr int kDiagBurst = 5;           // lines logged per window at most
inline constexpr double kDiagWindowS = 60;

struct BlynkDiag {
  enum class Level { info, warning, error } level = Level::warning;
  // json_text::printable: kMaxDiagTextChars bytes of the payload at most (+ "...").
  std::string text;
};
[[nodiscard]] const char* level_name(BlynkDiag::Level l);

// A JSON object with "level" and "msg" / "message" / "text" gives both; any
// other payload is the text itself, at level warning (Blynk sends diag when
// it sees the device misbehave).
BlynkDiag parse_blynk_diag(std::string_view payload);

// At most `burst` lines per `window_s`; the rest are counted, and the next
// line that is let through reports how many were left out.
class DiagLimiter {
 public:
  explicit DiagLimiter(int burst = kDiagBurst, double window_s = kDiagWindowS) : burst_(burst), window_s_(window_s) {}
  struct Verdict {
    bool log = false;
    std::int64_t suppressed_before = 0;  // left out since the last logged line
  };
  Verdict admit(double now_s);
  [[nodiscard]] std::int64_t suppressed_total() const { return suppressed_total_; }

 private:
  int burst_;
  double window_s_;
  double window_start_s_ = 0;
  int in_window_ = 0;
  bool started_ = false;
  std::int64_t suppressed_ = 0;
  std::int64_t suppressed_total_ = 0;
};

}  // namespace hydro::telemetry
