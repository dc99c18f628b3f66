#pragma once
// The envelope of a remote command (MQTT `cmd` topic, Blynk control writes),
// checked before it reaches the daemon's dispatcher. Pure: bytes in, verdict
// out. Which commands may come remotely, their fields, ranges and the remote
// dose limits are the dispatcher's, from the one operator-command table
// (hydro/common/operator_commands.hpp); it then applies the core's caps and
// lockouts. This layer only guarantees that nothing oversized, unparsable
// or with an unusable id or ts gets that far.
#include <nlohmann/json.hpp>

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

namespace hydro::telemetry {

inline constexpr std::size_t kMaxCommandBytes = 1024;

struct CommandVerdict {
  nlohmann::json id;                      // the request's id, null if absent or unusable
  std::optional<nlohmann::json> request;  // set when valid: the request in the socket schema, ts removed
  std::optional<double> sent_at_s;        // the optional "ts": Unix time the sender stamped
  std::string error_code;                 // bad_request when invalid
  std::string error_message;
  [[nodiscard]] bool ok() const { return request.has_value(); }
};

CommandVerdict validate_command_text(std::string_view payload);
CommandVerdict validate_command(const nlohmann::json& request);

// Why a remote command must not run although it is valid, or nullopt: it
// was retained (the broker replays it at every subscribe), or its "ts" is
// more than max_age_s away from now_s (queued during an outage, or a clock
// far off). Pure: the caller passes the clock.
std::optional<std::string> command_staleness(bool retained, const std::optional<double>& sent_at_s,
                                             double now_s, double max_age_s);

}  // namespace hydro::telemetry
