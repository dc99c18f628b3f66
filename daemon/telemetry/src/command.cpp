#include "hydro/telemetry/command.hpp"

#include "hydro/common/json_text.hpp"
#include "hydro/common/limits.hpp"

#include <array>
#include <cstdint>
#include <cmath>
#include <sstream>
#include <vector>

namespace hydro::telemetry {
namespace {

using nlohmann::json;

enum class Type { pump, integer, number };

struct Field {
  std::string_view name;
  Type type;
  double lo, hi;  // inclusive; for integer fields whole numbers only
};

struct Spec {
  std::string_view cmd;
  std::vector<Field> fields;  // all optional here; cross-field rules below
};

std::string fmt(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

const char* type_name(Type t) {
  switch (t) {
    case Type::pump: return "a pump name (ph_up, ph_down, ab_mix)";
    case Type::integer: return "an integer";
    case Type::number: return "a number";
  }
  return "";
}

std::vector<Spec> specs(const CommandLimits& l) {
  return {
      {"dose",
       {{"pump", Type::pump, 0, 0},
        {"ms", Type::integer, 1, static_cast<double>(l.max_dose_ms)},
        {"ml", Type::number, 0.001, l.max_dose_ml}}},
      {"pause", {}},
      {"resume", {}},
      {"ack", {{"alarm_id", Type::integer, 1, 9.007199254740992e15}}},
      {"set_band",
       {{"ph_min", Type::number, limits::kBandPhMin, limits::kBandPhMax},
        {"ph_max", Type::number, limits::kBandPhMin, limits::kBandPhMax},
        {"tds_min_ppm", Type::number, 0, limits::kBandTdsMaxPpm},
        {"tds_max_ppm", Type::number, 0, limits::kBandTdsMaxPpm}}},
  };
}

CommandVerdict reject(CommandVerdict v, std::string code, std::string message) {
  v.error_code = std::move(code);
  v.error_message = std::move(message);
  return v;
}

std::optional<std::string> check_field(const Field& f, const json& value) {
  const std::string name(f.name);
  if (f.type == Type::pump) {
    if (!value.is_string()) return name + " must be " + type_name(f.type);
    const auto& s = value.get_ref<const std::string&>();
    if (s != "ph_up" && s != "ph_down" && s != "ab_mix")
      return name + " must be one of ph_up, ph_down, ab_mix, got \"" + s.substr(0, 32) + "\"";
    return std::nullopt;
  }
  if (!value.is_number()) return name + " must be " + type_name(f.type) +
                                                       ", not " + value.type_name();
  const double d = value.get<double>();
  if (f.type == Type::integer && (value.is_number_float() && std::floor(d) != d))
    return name + " must be " + type_name(f.type) + ", got " + fmt(d);
  if (!std::isfinite(d) || d < f.lo || d > f.hi)
    return name + " must be within [" + fmt(f.lo) + ", " + fmt(f.hi) + "], got " + fmt(d);
  return std::nullopt;
}

}  // namespace

json error_reply(const json& id, std::string_view code, std::string_view message) {
  return {{"id", id}, {"ok", false}, {"error", {{"code", code}, {"message", message}}}};
}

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

CommandVerdict validate_command_text(std::string_view payload, const CommandLimits& limits) {
  if (payload.size() > kMaxCommandBytes)
    return reject({}, "bad_request",
                  "payload is " + std::to_string(payload.size()) + " bytes; the limit is " +
                      std::to_string(kMaxCommandBytes));
  const auto parsed = json_text::parse(payload);
  if (!parsed.ok())
    return reject({}, "bad_request", "payload is not valid JSON: " + parsed.error->str());
  return validate_command(parsed.value, limits);
}

CommandVerdict validate_command(const json& request, const CommandLimits& limits) {
  CommandVerdict v;
  if (!request.is_object())
    return reject(v, "bad_request", std::string("command must be a JSON object, not ") +
                                        request.type_name());
  if (auto it = request.find("id"); it != request.end()) {
    const bool usable = (it->is_string() && it->get_ref<const std::string&>().size() <= 64) ||
                        it->is_number_integer();
    if (!usable) return reject(v, "bad_request", "id must be an integer or a string of at most 64 characters");
    v.id = *it;
  }
  if (auto it = request.find("ts"); it != request.end()) {
    if (!it->is_number() || !std::isfinite(it->get<double>()))
      return reject(v, "bad_request", "ts must be a number (Unix time in seconds)");
    v.sent_at_s = it->get<double>();
  }
  auto cmd_it = request.find("cmd");
  if (cmd_it == request.end() || !cmd_it->is_string())
    return reject(v, "bad_request", "cmd is required and must be a string");
  const auto& cmd = cmd_it->get_ref<const std::string&>();
  const auto all = specs(limits);
  const Spec* spec = nullptr;
  for (const auto& s : all)
    if (s.cmd == cmd) spec = &s;
  if (spec == nullptr)
    return reject(v, "unknown_command",
                  "unknown command \"" + cmd.substr(0, 32) +
                      "\"; remote commands are dose, pause, resume, ack, set_band");

  for (const auto& [key, value] : request.items()) {
    if (key == "id" || key == "cmd" || key == "ts") continue;
    const Field* field = nullptr;
    for (const auto& f : spec->fields)
      if (f.name == key) field = &f;
    if (field == nullptr)
      return reject(v, "bad_request", "unknown field \"" + key.substr(0, 32) + "\" for " + cmd);
    if (auto err = check_field(*field, value)) return reject(v, "bad_request", *err);
  }

  auto has = [&](const char* k) { return request.contains(k); };
  if (cmd == "dose") {
    if (!has("pump")) return reject(v, "bad_request", "dose needs pump");
    if (has("ms") == has("ml")) return reject(v, "bad_request", "dose needs exactly one of ms or ml");
  } else if (cmd == "ack") {
    if (!has("alarm_id")) return reject(v, "bad_request", "ack needs alarm_id");
  } else if (cmd == "set_band") {
    if (request.size() - (has("id") ? 1 : 0) - (has("ts") ? 1 : 0) == 1)
      return reject(v, "bad_request", "set_band needs at least one of ph_min, ph_max, tds_min_ppm, tds_max_ppm");
    for (auto [lo, hi] : std::array<std::pair<const char*, const char*>, 2>{
             {{"ph_min", "ph_max"}, {"tds_min_ppm", "tds_max_ppm"}}}) {
      if (has(lo) && has(hi) && request[lo].get<double>() >= request[hi].get<double>())
        return reject(v, "bad_request", std::string(lo) + " must be less than " + hi);
    }
  }
  v.request = request;
  v.request->erase("ts");  // the dispatcher's schema has no ts
  (*v.request)["id"] = v.id;
  // 500.0 is a valid ms; the dispatcher gets it as the integer it is.
  for (const auto& f : spec->fields)
    if (f.type == Type::integer && request.contains(f.name))
      (*v.request)[std::string(f.name)] = static_cast<std::int64_t>(request[f.name].get<double>());
  return v;
}

}  // namespace hydro::telemetry
