#include "hydro/alerts/rules.hpp"

#include <algorithm>
#include <set>
#include <utility>

namespace hydro::alerts {
namespace {

constexpr std::int64_t kHourMs = 3'600'000;

// "hour", "10 s", "5 min", "2 h": the throttle window in a summary's words.
std::string window_text(int s) {
  if (s == 3600) return "hour";
  if (s % 3600 == 0) return std::to_string(s / 3600) + " h";
  if (s % 60 == 0) return std::to_string(s / 60) + " min";
  return std::to_string(s) + " s";
}

bool in_quiet(const QuietHours& q, int minute) {
  if (q.start_min == q.end_min) return false;
  if (q.start_min < q.end_min) return minute >= q.start_min && minute < q.end_min;
  return minute >= q.start_min || minute < q.end_min;  // spans midnight
}

}  // namespace

const char* to_string(ChannelType t) {
  switch (t) {
    case ChannelType::ntfy:
      return "ntfy";
    case ChannelType::webhook:
      return "webhook";
    case ChannelType::email:
      return "email";
    case ChannelType::blynk:
      return "blynk";
  }
  return "webhook";
}

const char* to_string(Notification::Kind k) {
  switch (k) {
    case Notification::Kind::raised:
      return "raised";
    case Notification::Kind::repeat:
      return "repeat";
    case Notification::Kind::cleared:
      return "cleared";
    case Notification::Kind::summary:
      return "summary";
    case Notification::Kind::test:
      return "test";
    case Notification::Kind::digest:
      return "digest";
  }
  return "raised";
}

Rules::Rules(AlertsConfig config, std::string reservoir)
    : cfg_(std::move(config)), reservoir_(std::move(reservoir)), channels_(cfg_.channels.size()) {}

void Rules::reconfigure(AlertsConfig config) {
  std::vector<ChannelState> channels(config.channels.size());
  for (std::size_t c = 0; c < config.channels.size(); ++c) {
    for (std::size_t old = 0; old < cfg_.channels.size(); ++old) {
      if (cfg_.channels[old].name != config.channels[c].name) continue;
      channels[c] = std::move(channels_[old]);
      for (auto& n : channels[c].held) n.channel = c;
    }
  }
  cfg_ = std::move(config);
  channels_ = std::move(channels);
}

bool Rules::quiet(const Time& t) const {
  return cfg_.quiet_hours && in_quiet(*cfg_.quiet_hours, t.local_minute);
}

std::size_t Rules::held() const {
  std::size_t n = 0;
  for (const auto& c : channels_) n += c.held.size();
  return n;
}

Notification Rules::make(Notification::Kind kind, std::int64_t id, const Open& a, const Time& t,
                         std::int64_t repeat) const {
  Notification n;
  n.kind = kind;
  n.alarm_id = id;
  n.code = a.code;
  n.severity = severity_of(a.code);
  n.created_ms = t.wall_ms;
  const std::string sid = std::to_string(id);
  switch (kind) {
    case Notification::Kind::raised:
      n.key = "a" + sid + ".raised";
      n.title = reservoir_ + ": " + a.code + " (" + to_string(n.severity) + ")";
      n.message = a.message;
      break;
    case Notification::Kind::repeat:
      n.key = "a" + sid + ".repeat" + std::to_string(repeat);
      n.title = reservoir_ + ": " + a.code + " still open (" + to_string(n.severity) + ")";
      n.message = a.message + " (not acknowledged; hydroctl ack " + sid + ")";
      break;
    case Notification::Kind::cleared:
      n.key = "a" + sid + ".cleared";
      n.title = reservoir_ + ": " + a.code + " cleared";
      n.message = "alarm " + sid + " (" + a.code + ") cleared";
      break;
    case Notification::Kind::summary:
    case Notification::Kind::test:
    case Notification::Kind::digest:
      break;  // not an alarm's
  }
  return n;
}

void Rules::fan_out(Notification n, const Time& t, std::vector<Notification>& out) {
  const bool hold = quiet(t) && n.severity != Severity::critical;
  for (std::size_t c = 0; c < cfg_.channels.size(); ++c) {
    if (n.severity < cfg_.channels[c].min_severity) continue;
    Notification copy = n;
    copy.channel = c;
    if (hold)
      channels_[c].held.push_back(std::move(copy));
    else
      pass_throttle(std::move(copy), t, out);
  }
}

void Rules::pass_throttle(Notification n, const Time& t, std::vector<Notification>& out) {
  auto& s = channels_[n.channel];
  if (s.window_start_ms < 0) {
    s.window_start_ms = t.wall_ms;
    s.sent_in_window = 0;
  }
  if (s.sent_in_window < cfg_.throttle_per_hour) {
    ++s.sent_in_window;
    out.push_back(std::move(n));
    return;
  }
  ++s.suppressed;
  s.suppressed_max = std::max(s.suppressed_max, n.severity);
  ++s.suppressed_codes[n.code + " " + to_string(n.kind)];
}

void Rules::close_windows(const Time& t, std::vector<Notification>& out) {
  for (std::size_t c = 0; c < channels_.size(); ++c) {
    auto& s = channels_[c];
    const std::int64_t window_ms = std::int64_t{cfg_.throttle_window_s} * 1000;
    if (s.window_start_ms < 0 || t.wall_ms - s.window_start_ms < window_ms) continue;
    if (s.suppressed > 0) {
      Notification n;
      n.kind = Notification::Kind::summary;
      n.channel = c;
      n.key = "summary." + std::to_string(s.window_start_ms);
      n.severity = s.suppressed_max;
      n.created_ms = t.wall_ms;
      const auto window = window_text(cfg_.throttle_window_s);
      n.title =
          reservoir_ + ": " + std::to_string(s.suppressed) + " more alerts in the last " + window;
      n.message = "not sent one by one (at most " + std::to_string(cfg_.throttle_per_hour) +
                  " per " + window + "):";
      for (const auto& [what, count] : s.suppressed_codes)
        n.message += " " + what + " x" + std::to_string(count) + ";";
      n.message.pop_back();
      out.push_back(std::move(n));
    }
    s.window_start_ms = -1;
    s.sent_in_window = 0;
    s.suppressed = 0;
    s.suppressed_max = Severity::info;
    s.suppressed_codes.clear();
  }
}

std::vector<Notification> Rules::restore(const std::vector<OpenAlarm>& open, const Time& t) {
  std::vector<Notification> out;
  for (const auto& a : open) {
    Open o{a.code, a.message, a.raised_at_ms, a.acked, 0};
    auto n = make(Notification::Kind::raised, a.alarm_id, o, t);
    open_[a.alarm_id] = std::move(o);
    fan_out(std::move(n), t, out);
  }
  return out;
}

std::vector<Notification> Rules::on_event(const AlarmEvent& e, const Time& t) {
  std::vector<Notification> out;
  close_windows(t, out);
  switch (e.kind) {
    case AlarmEvent::Kind::raised: {
      if (open_.contains(e.alarm_id)) break;  // the same alarm again
      Open o{e.code, e.message, t.wall_ms, false, 0};
      auto n = make(Notification::Kind::raised, e.alarm_id, o, t);
      open_[e.alarm_id] = std::move(o);
      fan_out(std::move(n), t, out);
      break;
    }
    case AlarmEvent::Kind::cleared: {
      Open o{e.code, "", t.wall_ms, false, 0};
      if (auto it = open_.find(e.alarm_id); it != open_.end()) {
        o = it->second;
        open_.erase(it);
      }
      if (cfg_.send_clears) fan_out(make(Notification::Kind::cleared, e.alarm_id, o, t), t, out);
      break;
    }
    case AlarmEvent::Kind::acked:
      if (auto it = open_.find(e.alarm_id); it != open_.end()) it->second.acked = true;
      break;
  }
  return out;
}

std::vector<Notification> Rules::digest(const Day& day, std::string title, std::string message,
                                        const Time& t) {
  Notification n;
  n.kind = Notification::Kind::digest;
  n.key = digest_key(day);
  n.severity = Severity::info;
  n.title = std::move(title);
  n.message = std::move(message);
  n.created_ms = t.wall_ms;
  std::vector<Notification> out;
  close_windows(t, out);
  fan_out(std::move(n), t, out);
  return out;
}

std::vector<Notification> Rules::tick(const Time& t) {
  std::vector<Notification> out;
  close_windows(t, out);
  if (cfg_.repeat_h > 0) {
    const auto every_ms = static_cast<std::int64_t>(cfg_.repeat_h * kHourMs);
    for (auto& [id, a] : open_) {
      if (a.acked || every_ms <= 0) continue;
      const std::int64_t due = (t.wall_ms - a.raised_at_ms) / every_ms;
      if (due <= a.repeats) continue;
      a.repeats = due;
      fan_out(make(Notification::Kind::repeat, id, a, t, due), t, out);
    }
  }
  if (!quiet(t)) {
    for (auto& s : channels_) {
      if (s.held.empty()) continue;
      // A raise and its clear both held: the grower sleeps through an alarm
      // that came and went, and wakes to neither.
      std::set<std::int64_t> raised, cleared;
      for (const auto& n : s.held) {
        if (n.kind == Notification::Kind::raised) raised.insert(n.alarm_id);
        if (n.kind == Notification::Kind::cleared) cleared.insert(n.alarm_id);
      }
      auto held = std::exchange(s.held, {});
      for (auto& n : held) {
        if (raised.contains(n.alarm_id) && cleared.contains(n.alarm_id)) continue;
        pass_throttle(std::move(n), t, out);
      }
    }
  }
  return out;
}

}  // namespace hydro::alerts
