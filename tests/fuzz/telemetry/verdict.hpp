#pragma once
// What every remote command (MQTT, Blynk) must satisfy, through both stages
// hydrod runs: the telemetry envelope gives a socket request or an error with
// a message, and the dispatcher's parse with a remote origin gives a remote
// command within the remote limits (never the water pump) or an error with a
// code and a message. Every reply must serialise.
#include <string>

#include "fuzz_input.hpp"
#include "hydro/app/requests.hpp"
#include "hydro/common/reply.hpp"
#include "hydro/telemetry/command.hpp"

namespace hydro::fuzz {

inline constexpr hydro::app::Origin kRemote{true, 60000, 100};

inline void check_verdict(const hydro::telemetry::CommandVerdict& v) {
  const nlohmann::json reply = v.ok() ? *v.request : hydro::error_reply(v.id, v.error_code, v.error_message);
  (void)reply.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  if (!v.ok()) {
    HYDRO_FUZZ_CHECK(v.error_code == "bad_request", "code %s", v.error_code.c_str());
    HYDRO_FUZZ_CHECK(!v.error_message.empty(), "error without a message");
    return;
  }
  const nlohmann::json& r = *v.request;
  HYDRO_FUZZ_CHECK(r.is_object() && r.contains("id") && !r.contains("ts"), "%s", r.dump().c_str());
  const auto parsed = hydro::app::parse_request(r, 1'714'557'600'000, kRemote);
  if (!parsed.command) {
    HYDRO_FUZZ_CHECK(parsed.error_code == "bad_request" || parsed.error_code == "unknown_command",
                     "code %s", parsed.error_code.c_str());
    HYDRO_FUZZ_CHECK(!parsed.error_message.empty(), "error without a message");
    return;
  }
  const auto& cmd = *parsed.command;
  HYDRO_FUZZ_CHECK(std::holds_alternative<hydro::app::DoseCmd>(cmd) ||
                       std::holds_alternative<hydro::app::PauseCmd>(cmd) ||
                       std::holds_alternative<hydro::app::ResumeCmd>(cmd) ||
                       std::holds_alternative<hydro::app::AckCmd>(cmd) ||
                       std::holds_alternative<hydro::app::SetBandCmd>(cmd),
                   "a socket-only command came remotely: %s", r.dump().c_str());
  if (const auto* dose = std::get_if<hydro::app::DoseCmd>(&cmd)) {
    HYDRO_FUZZ_CHECK(dose->pump != hydro::core::Pump::water, "water remotely: %s", r.dump().c_str());
    HYDRO_FUZZ_CHECK(dose->pulse_ms.has_value() != dose->volume_ml.has_value(), "%s", r.dump().c_str());
    HYDRO_FUZZ_CHECK(!dose->pulse_ms || (*dose->pulse_ms >= 1 && *dose->pulse_ms <= kRemote.max_dose_ms),
                     "%s", r.dump().c_str());
    HYDRO_FUZZ_CHECK(!dose->volume_ml || (*dose->volume_ml > 0 && *dose->volume_ml <= kRemote.max_dose_ml),
                     "%s", r.dump().c_str());
  }
}

}  // namespace hydro::fuzz
