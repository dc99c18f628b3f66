#include "hydro/telemetry/command.hpp"

#include "hydro/common/json_text.hpp"

#include <cmath>
#include <sstream>

namespace hydro::telemetry {
namespace {

using nlohmann::json;

std::string fmt(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

CommandVerdict reject(CommandVerdict v, std::string message) {
  v.error_code = "bad_request";
  v.error_message = std::move(message);
  return v;
}

}  // namespace

std::optional<std::string> command_staleness(bool retained, const std::optional<double>& sent_at_s,
                                             double now_s, double max_age_s) {
  if (retained)
    return std::string(
        "retained command not executed: a retained message on a command topic would run again "
        "at every restart (publish commands with retain=false; clear it with an empty retained "
        "message)");
  if (sent_at_s && std::abs(now_s - *sent_at_s) > max_age_s)
    return "command stamped ts=" + json(*sent_at_s).dump() + " is " + fmt(now_s - *sent_at_s) +
           " s old; commands older than mqtt.max_command_age_s (" + fmt(max_age_s) +
           " s) are not executed";
  return std::nullopt;
}

CommandVerdict validate_command_text(std::string_view payload) {
  if (payload.size() > kMaxCommandBytes)
    return reject({}, "payload is " + std::to_string(payload.size()) + " bytes; the limit is " +
                          std::to_string(kMaxCommandBytes));
  const auto parsed = json_text::parse(payload);
  if (!parsed.ok()) return reject({}, "payload is not valid JSON: " + parsed.error->str());
  return validate_command(parsed.value);
}

CommandVerdict validate_command(const json& request) {
  CommandVerdict v;
  if (!request.is_object())
    return reject(v, std::string("command must be a JSON object, not ") + request.type_name());
  if (auto it = request.find("id"); it != request.end()) {
    const bool usable = (it->is_string() && it->get_ref<const std::string&>().size() <= 64) ||
                        it->is_number_integer();
    if (!usable) return reject(v, "id must be an integer or a string of at most 64 characters");
    v.id = *it;
  }
  if (auto it = request.find("ts"); it != request.end()) {
    if (!it->is_number() || !std::isfinite(it->get<double>()))
      return reject(v, "ts must be a number (Unix time in seconds)");
    v.sent_at_s = it->get<double>();
  }
  v.request = request;
  v.request->erase("ts");  // the dispatcher's schema has no ts
  (*v.request)["id"] = v.id;
  return v;
}

}  // namespace hydro::telemetry
