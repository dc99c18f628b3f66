#include "alert_service.hpp"

#include <utility>

namespace hydro::app {

using json = nlohmann::json;

AlertService::AlertService(const alerts::AlertsConfig& cfg, const std::string& reservoir,
                           const std::string& state_dir, Post post, OnRejected on_rejected)
    : rules_(cfg, reservoir) {
  delivery_ = std::make_unique<alerts::Delivery>(
      cfg, reservoir, state_dir + "/alerts-outbox.sqlite", alerts::Delivery::Options{},
      [post = std::move(post), on_rejected = std::move(on_rejected)](
          const std::string& ch, const std::string& why) { post([=] { on_rejected(ch, why); }); });
}

std::string AlertService::channel_alarm(const std::string& channel) {
  return "alert_channel_" + channel;
}

alerts::Time AlertService::time_of(const core::Now& n) {
  const std::int64_t local_s = n.wall_ms / 1000 + n.utc_offset_s;
  const std::int64_t day_s = ((local_s % 86400) + 86400) % 86400;
  return {n.wall_ms, static_cast<int>(day_s / 60)};
}

void AlertService::restore(const core::PersistentState& state, const core::Now& n) {
  std::vector<alerts::OpenAlarm> open;
  for (const auto& a : state.alarms)
    open.push_back({a.id, a.code, a.message, a.raised_at_ms, a.acked});
  delivery_->submit(rules_.restore(open, time_of(n)));
}

void AlertService::on_event(const json& event, const core::Now& n) {
  const auto type = event.value("type", "");
  alerts::AlarmEvent e;
  if (type == "alarm_raised")
    e.kind = alerts::AlarmEvent::Kind::raised;
  else if (type == "alarm_cleared")
    e.kind = alerts::AlarmEvent::Kind::cleared;
  else
    return;
  e.alarm_id = event.value("alarm_id", std::int64_t{0});
  e.code = event.value("code", "");
  e.message = event.value("message", "");
  delivery_->submit(rules_.on_event(e, time_of(n)));
}

void AlertService::tick(const core::PersistentState& state, const core::Now& n) {
  const auto t = time_of(n);
  for (const auto& a : state.alarms)
    if (a.acked) rules_.on_event({alerts::AlarmEvent::Kind::acked, a.id, a.code, ""}, t);
  delivery_->submit(rules_.tick(t));
}

json AlertService::status_json() const {
  json channels = json::array();
  for (const auto& s : delivery_->status()) {
    channels.push_back({{"name", s.name},
                        {"type", alerts::to_string(s.type)},
                        {"last_success_ms", s.last_success_ms ? json(s.last_success_ms) : json()},
                        {"last_error", s.last_error.empty() ? json() : json(s.last_error)},
                        {"last_error_ms", s.last_error_ms ? json(s.last_error_ms) : json()},
                        {"queued", s.queued},
                        {"sent", s.sent},
                        {"dropped", s.dropped},
                        {"rejected", s.rejected}});
  }
  return {{"channels", std::move(channels)}, {"held", rules_.held()}};
}

}  // namespace hydro::app
