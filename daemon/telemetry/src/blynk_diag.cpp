#include "hydro/telemetry/blynk_diag.hpp"

#include "hydro/common/json_text.hpp"

namespace hydro::telemetry {
namespace {

// Bounded and unable to forge log lines (hydro::json_text::printable).
std::string printable(std::string_view s) { return json_text::printable(s, kMaxDiagTextChars); }

BlynkDiag::Level parse_level(std::string_view s) {
  if (s == "error" || s == "err" || s == "critical" || s == "fatal") return BlynkDiag::Level::error;
  if (s == "info" || s == "debug" || s == "trace" || s == "notice") return BlynkDiag::Level::info;
  return BlynkDiag::Level::warning;
}

}  // namespace

const char* level_name(BlynkDiag::Level l) {
  switch (l) {
    case BlynkDiag::Level::info: return "info";
    case BlynkDiag::Level::warning: return "warning";
    case BlynkDiag::Level::error: return "error";
  }
  return "warning";
}

BlynkDiag parse_blynk_diag(std::string_view payload) {
  BlynkDiag d;
  // Only a small payload is worth parsing; a large one is shown cut anyway.
  if (payload.size() <= 4096 && !payload.empty() && payload.front() == '{') {
    const auto parsed = json_text::parse(payload);
    if (parsed.ok() && parsed.value.is_object()) {
      const auto& v = parsed.value;
      if (auto it = v.find("level"); it != v.end() && it->is_string())
        d.level = parse_level(it->get_ref<const std::string&>());
      // An empty message says nothing: the whole payload is shown instead.
      for (const char* key : {"msg", "message", "text"})
        if (auto it = v.find(key); it != v.end() && it->is_string() && !it->get_ref<const std::string&>().empty()) {
          d.text = printable(it->get_ref<const std::string&>());
          return d;
        }
    }
  }
  d.text = payload.empty() ? "(empty)" : printable(payload);
  return d;
}

DiagLimiter::Verdict DiagLimiter::admit(double now_s) {
  if (!started_ || now_s - window_start_s_ >= window_s_ || now_s < window_start_s_) {
    started_ = true;
    window_start_s_ = now_s;
    in_window_ = 0;
  }
  if (in_window_ >= burst_) {
    ++suppressed_;
    ++suppressed_total_;
    return {};
  }
  ++in_window_;
  Verdict v{true, suppressed_};
  suppressed_ = 0;
  return v;
}

}  // namespace hydro::telemetry
