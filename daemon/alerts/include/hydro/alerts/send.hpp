#pragma once
// One delivery attempt of one alert to one channel, with libcurl: ntfy and
// the webhook over HTTP(S), e-mail over SMTP (STARTTLS or TLS). Blocking:
// called on the delivery thread only. The bodies are built here, the JSON
// with nlohmann (never by pasting text), the e-mail's header lines without
// a CR or LF from any value.
#include <cstdint>
#include <string>

#include "hydro/alerts/config.hpp"
#include "hydro/alerts/rules.hpp"

namespace hydro::alerts {

struct SendResult {
  // accepted: HTTP 2xx / SMTP 250. retry: the network, a timeout, 5xx, 429,
  // 408. rejected: the channel refuses its configuration (another 4xx, bad
  // authentication): retrying will not help.
  enum class Outcome : std::uint8_t { accepted, retry, rejected } outcome = Outcome::retry;
  std::string detail;  // "HTTP 500", "connect: Connection refused", ... never a secret
};
const char* to_string(SendResult::Outcome o);

// Outcome of an HTTP status (0: no response).
SendResult::Outcome classify_http(long status);

std::string webhook_body(const std::string& reservoir, const std::string& channel,
                         const Notification& n);
// The whole message, CRLF line ends: From, To, Subject, Date, Message-ID.
std::string email_message(const ChannelConfig& c, const std::string& reservoir,
                          const Notification& n, std::int64_t now_ms);

// Blynk's event/<code> with its description (docs/alerts.md "Blynk"): the
// alarm's code for a raise or a repeat, alarm_cleared, alert_summary,
// alert_test and daily_digest for the others; the description is the
// title and text, cut to Blynk's 300 characters at a UTF-8 boundary.
struct BlynkEvent {
  std::string code;
  std::string description;
};
BlynkEvent blynk_event(const Notification& n);
inline constexpr std::size_t kBlynkDescriptionMax = 300;

// ntfy, webhook and e-mail; a Blynk channel goes through the telemetry link
// (Delivery's BlynkSend) and is refused here.
SendResult send_alert(const ChannelConfig& c, const std::string& reservoir, const Notification& n,
                      std::int64_t now_ms, int timeout_s);

}  // namespace hydro::alerts
