#pragma once
// The root key `alerts` of hydrod's config as plain structs (docs/alerts.md).
// Parsed by hydro::config (daemon/config/src/alerts.cpp); secrets are read
// from their files there and live only in these structs, never in a log line
// or status.
#include <optional>
#include <string>
#include <vector>

#include "hydro/alerts/severity.hpp"

namespace hydro::alerts {

enum class ChannelType : std::uint8_t { ntfy, webhook, email, blynk };
const char* to_string(ChannelType t);

struct ChannelConfig {
  ChannelType type = ChannelType::webhook;
  std::string name;  // unique; default the type, then type_2, ...
  Severity min_severity = Severity::info;
  std::string url;       // ntfy: server URL; webhook: the endpoint
  std::string topic;     // ntfy
  std::string token;     // secret from token_file: Authorization: Bearer
  std::string smtp_url;  // email: smtp:// (STARTTLS) or smtps:// (TLS)
  std::string from;      // email
  std::vector<std::string> to;
  std::string user;
  std::string password;  // secret from password_file
  bool operator==(const ChannelConfig&) const = default;
};

// Local time of day, minutes since midnight; start > end spans midnight.
struct QuietHours {
  int start_min = 0;
  int end_min = 0;
  bool operator==(const QuietHours&) const = default;
};

// The daily digest of yesterday (digest.hpp), at local time `at_min`.
struct DigestConfig {
  int at_min = 8 * 60;
  bool operator==(const DigestConfig&) const = default;
};

struct AlertsConfig {
  std::vector<ChannelConfig> channels;  // empty: no alerts (as before alerts existed)
  bool send_clears = true;
  double repeat_h = 12;        // re-send an unacknowledged alarm this often; 0: never
  double max_age_h = 48;       // an undelivered alert is dropped after this
  // Per channel: at most throttle_per_hour alerts in a window of
  // throttle_window_s from its first alert, then one summary when it ends.
  // The key keeps its name (docs and scripts use it); the window is an hour
  // unless set shorter or longer.
  int throttle_per_hour = 10;
  int throttle_window_s = 3600;
  std::optional<QuietHours> quiet_hours;
  std::optional<DigestConfig> digest;  // absent: no digest
  [[nodiscard]] bool enabled() const { return !channels.empty(); }
  bool operator==(const AlertsConfig&) const = default;
};

}  // namespace hydro::alerts
