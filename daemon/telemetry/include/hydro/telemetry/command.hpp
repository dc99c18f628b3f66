#pragma once
// Validation of remote commands (MQTT `cmd` topic, Blynk control writes)
// before they reach the daemon's dispatcher. Pure: bytes in, verdict out.
// The dispatcher validates again against the core's caps and lockouts; this
// layer only guarantees that nothing malformed, oversized, unknown or out of
// range gets that far.
#include <nlohmann/json.hpp>

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

namespace hydro::telemetry {

inline constexpr std::size_t kMaxCommandBytes = 1024;

struct CommandLimits {
  int max_dose_ms = 60000;
  double max_dose_ml = 100;
};

struct CommandVerdict {
  nlohmann::json id;                      // the request's id, null if absent or unusable
  std::optional<nlohmann::json> request;  // set when valid: {"id","cmd",...} in the socket schema
  std::optional<double> sent_at_s;        // the optional "ts": Unix time the sender stamped
  std::string error_code;                 // bad_request | unknown_command when invalid
  std::string error_message;
  [[nodiscard]] bool ok() const { return request.has_value(); }
};

CommandVerdict validate_command_text(std::string_view payload, const CommandLimits& limits);
CommandVerdict validate_command(const nlohmann::json& request, const CommandLimits& limits);

// Why a remote command must not run although it is valid, or nullopt: it
// was retained (the broker replays it at every subscribe), or its "ts" is
// more than max_age_s away from now_s (queued during an outage, or a clock
// far off). Pure: the caller passes the clock.
std::optional<std::string> command_staleness(bool retained, const std::optional<double>& sent_at_s,
                                             double now_s, double max_age_s);

// A reply in the control socket's schema.
nlohmann::json error_reply(const nlohmann::json& id, std::string_view code,
                           std::string_view message);

}  // namespace hydro::telemetry
