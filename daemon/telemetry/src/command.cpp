#include "hydro/telemetry/command.hpp"

#include "hydro/common/json_text.hpp"
#include "hydro/common/reply.hpp"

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

std::optional<std::string> command_staleness(const Delivery& delivery, double now_s,
                                             const Freshness& rules) {
  if (delivery.retained)
    return std::string(
        "retained command not executed: a retained message on a command topic would run again "
        "at every restart (publish commands with retain=false; clear it with an empty retained "
        "message)");
  if (const auto& sent = delivery.sent_at_s; sent && std::abs(now_s - *sent) > rules.max_age_s)
    return "command stamped ts=" + json_text::dump(*sent) + " is " + fmt(now_s - *sent) +
           " s old; commands older than mqtt.max_command_age_s (" + fmt(rules.max_age_s) +
           " s) are not executed";
  if (delivery.since_subscribe_s < rules.sync_window_s)
    return "write not executed: it came " + fmt(delivery.since_subscribe_s) +
           " s after subscribing, within blynk.sync_window_s (" + fmt(rules.sync_window_s) +
           " s), when the server replays stored values (its state sync at connect), not a new "
           "command; send it again";
  return std::nullopt;
}

bool RecentCommands::deduplicated(const json& id) {
  if (id.is_number_integer()) return true;
  if (!id.is_string()) return false;
  const auto& s = id.get_ref<const std::string&>();
  return !s.starts_with("ha-") && !s.starts_with("blynk-");
}

void RecentCommands::expire(double now_s) {
  while (!entries_.empty() && now_s - entries_.front().at_s > window_s_) entries_.pop_front();
}

std::optional<json> RecentCommands::duplicate(const json& id, double now_s) {
  if (!deduplicated(id)) return std::nullopt;
  expire(now_s);
  for (const auto& e : entries_) {
    if (e.id != id) continue;
    json r = error_reply(id, "duplicate",
                         "command id " + json_text::dump(id) + " already ran " +
                             fmt(std::round((now_s - e.at_s) * 10) / 10) +
                             " s ago and is not run again (ids are remembered for " +
                             fmt(window_s_) + " s); its reply is in \"original\"");
    r["original"] = e.reply;
    return r;
  }
  return std::nullopt;
}

void RecentCommands::ran(const json& id, const json& reply, double now_s) {
  if (!deduplicated(id)) return;
  if (reply.value("ok", false) == false) {
    const auto code = reply.contains("error") ? reply["error"].value("code", "") : "";
    if (code == "bad_request" || code == "unknown_command") return;
  }
  expire(now_s);
  if (entries_.size() >= capacity_) entries_.pop_front();
  entries_.push_back({id, reply, now_s});
}

void CommandCounts::refused(std::string why) {
  ++rejected_;
  last_error_ = std::move(why);
}

void CommandCounts::answered(const json& reply) {
  if (reply.value("ok", false)) {
    ++accepted_;
    return;
  }
  ++rejected_;
  last_error_ = reply.contains("error") ? json_text::dump(reply["error"]) : "failed";
}

json CommandCounts::health() const {
  return {{"accepted", accepted_},
          {"rejected", rejected_},
          {"last_error", last_error_.empty() ? json() : json(last_error_)}};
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
