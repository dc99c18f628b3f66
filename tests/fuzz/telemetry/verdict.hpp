#pragma once
// What every remote command verdict (MQTT, Blynk) must satisfy: a valid one
// is a socket request within the remote limits; anything else an error with
// a code and a message; and the reply must serialise.
#include <string>

#include "fuzz_input.hpp"
#include "hydro/telemetry/command.hpp"

namespace hydro::fuzz {

inline void check_verdict(const hydro::telemetry::CommandVerdict& v, const hydro::telemetry::CommandLimits& limits) {
  const nlohmann::json reply = v.ok() ? *v.request : hydro::telemetry::error_reply(v.id, v.error_code, v.error_message);
  (void)reply.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  if (!v.ok()) {
    HYDRO_FUZZ_CHECK(v.error_code == "bad_request" || v.error_code == "unknown_command", "code %s",
                     v.error_code.c_str());
    HYDRO_FUZZ_CHECK(!v.error_message.empty(), "error without a message");
    return;
  }
  const nlohmann::json& r = *v.request;
  HYDRO_FUZZ_CHECK(r.is_object() && r.contains("id") && r["cmd"].is_string(), "%s", r.dump().c_str());
  if (r["cmd"] == "dose") {
    HYDRO_FUZZ_CHECK(r.contains("ms") != r.contains("ml"), "%s", r.dump().c_str());
    if (r.contains("ms"))
      HYDRO_FUZZ_CHECK(r["ms"].is_number_integer() && r["ms"].get<std::int64_t>() >= 1 &&
                           r["ms"].get<std::int64_t>() <= limits.max_dose_ms,
                       "%s", r.dump().c_str());
    if (r.contains("ml"))
      HYDRO_FUZZ_CHECK(r["ml"].get<double>() > 0 && r["ml"].get<double>() <= limits.max_dose_ml,
                       "%s", r.dump().c_str());
  }
}

}  // namespace hydro::fuzz
