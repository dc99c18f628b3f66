#pragma once
// Reply envelopes of the control socket schema (docs/socket.md), shared by the
// socket transport, the command dispatcher and MQTT/Blynk, so all speak the
// same shape.
#include <nlohmann/json.hpp>

#include <string>
#include <string_view>

namespace hydro {

inline nlohmann::json ok_reply(const nlohmann::json& id, nlohmann::json result) {
  return {{"id", id}, {"ok", true}, {"result", std::move(result)}};
}

// code: bad_request | unknown_command | refused | internal (and, on MQTT,
// duplicate: telemetry's RecentCommands)
inline nlohmann::json error_reply(const nlohmann::json& id, std::string_view code,
                                  std::string_view message) {
  return {{"id", id},
          {"ok", false},
          {"error", {{"code", code}, {"message", message}}}};
}

}  // namespace hydro
