#pragma once
// What every remote command (MQTT, Blynk) must satisfy, through both stages
// hydrod runs: the telemetry envelope gives a socket request or an error with
// a message, and the dispatcher's parse with a remote origin gives a remote
// command within the remote limits (never the water pump) or an error with a
// code and a message. Every reply, and the state published after it (which
// carries the telemetry's command counts and last error, and Blynk's last
// command), must serialise, and its text must be valid UTF-8 where it is made:
// issue 20 found hydrod aborting at exactly that publish.
#include <string>

#include "fuzz_input.hpp"
#include "hydro/app/requests.hpp"
#include "hydro/common/json_text.hpp"
#include "hydro/common/reply.hpp"
#include "hydro/telemetry/command.hpp"

namespace hydro::fuzz {

inline constexpr hydro::app::Origin kRemote{true, 60000, 100};

// Valid UTF-8 at the source: nlohmann's strict dump, which throws on
// anything else, must not throw; and the daemon's dump must parse back.
inline void check_serialises(const nlohmann::json& j, const char* what) {
  try {
    (void)j.dump();
  } catch (const nlohmann::json::type_error& e) {
    HYDRO_FUZZ_CHECK(false, "%s holds text that is not UTF-8: %s", what, e.what());
  }
  const std::string text = hydro::json_text::dump(j);
  HYDRO_FUZZ_CHECK(hydro::json_text::parse(text).ok(), "%s does not parse back: %s", what,
                   text.c_str());
}

// The reply on cmd/result, then the state publish after it, built as the
// telemetry edge builds them (CommandCounts is the one hydrod keeps).
inline void check_publishes(const nlohmann::json& reply) {
  check_serialises(reply, "the reply");
  hydro::telemetry::CommandCounts counts;
  counts.answered(reply);
  if (reply.contains("error") && reply["error"].contains("message"))
    counts.refused(reply["error"]["message"].get<std::string>());
  const nlohmann::json state = {
      {"telemetry",
       {{"commands", counts.health()},
        {"blynk", {{"last_command", {{"datastream", "V1"}, {"reply", reply}}}}}}}};
  check_serialises(state, "the state");
}

inline void check_verdict(const hydro::telemetry::CommandVerdict& v) {
  if (!v.ok()) {
    check_publishes(hydro::error_reply(v.id, v.error_code, v.error_message));
    HYDRO_FUZZ_CHECK(v.error_code == "bad_request", "code %s", v.error_code.c_str());
    HYDRO_FUZZ_CHECK(!v.error_message.empty(), "error without a message");
    return;
  }
  const nlohmann::json& r = *v.request;
  HYDRO_FUZZ_CHECK(r.is_object() && r.contains("id") && !r.contains("ts"), "%s", hydro::json_text::dump(r).c_str());
  const auto parsed = hydro::app::parse_request(r, 1'714'557'600'000, kRemote);
  if (!parsed.command) {
    HYDRO_FUZZ_CHECK(parsed.error_code == "bad_request" || parsed.error_code == "unknown_command",
                     "code %s", parsed.error_code.c_str());
    HYDRO_FUZZ_CHECK(!parsed.error_message.empty(), "error without a message");
    check_publishes(hydro::error_reply(parsed.id, parsed.error_code, parsed.error_message));
    return;
  }
  // The request itself is never serialised as it is (a Blynk control's pump
  // comes from the config, which allows only the three names); the reply is.
  check_publishes(hydro::ok_reply(parsed.id, nlohmann::json::object()));
  const auto& cmd = *parsed.command;
  HYDRO_FUZZ_CHECK(std::holds_alternative<hydro::app::DoseCmd>(cmd) ||
                       std::holds_alternative<hydro::app::PauseCmd>(cmd) ||
                       std::holds_alternative<hydro::app::ResumeCmd>(cmd) ||
                       std::holds_alternative<hydro::app::AckCmd>(cmd) ||
                       std::holds_alternative<hydro::app::SetBandCmd>(cmd),
                   "a socket-only command came remotely: %s", hydro::json_text::dump(r).c_str());
  if (const auto* dose = std::get_if<hydro::app::DoseCmd>(&cmd)) {
    HYDRO_FUZZ_CHECK(dose->pump != hydro::core::Pump::water, "water remotely: %s", hydro::json_text::dump(r).c_str());
    HYDRO_FUZZ_CHECK(dose->pulse_ms.has_value() != dose->volume_ml.has_value(), "%s", hydro::json_text::dump(r).c_str());
    HYDRO_FUZZ_CHECK(!dose->pulse_ms || (*dose->pulse_ms >= 1 && *dose->pulse_ms <= kRemote.max_dose_ms),
                     "%s", hydro::json_text::dump(r).c_str());
    HYDRO_FUZZ_CHECK(!dose->volume_ml || (*dose->volume_ml > 0 && *dose->volume_ml <= kRemote.max_dose_ml),
                     "%s", hydro::json_text::dump(r).c_str());
  }
}

}  // namespace hydro::fuzz
