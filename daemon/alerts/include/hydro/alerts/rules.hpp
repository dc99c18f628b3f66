#pragma once
// The alert rules: alarm events and the time in, notifications per channel
// out. Pure: no I/O and no clock of its own, so its tests run on a virtual
// clock; the delivery edge writes every notification to the outbox before
// sending it. A notification's `key` is its identity within its channel
// ("a<id>.raised", "a<id>.repeat<n>", "a<id>.cleared", "summary.<ms>"),
// built from the alarm id, which survives a restart: an alarm still open
// after a restart maps to the same keys, so the outbox's unique key stops a
// second alert.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "hydro/alerts/config.hpp"
#include "hydro/alerts/digest.hpp"
#include "hydro/alerts/severity.hpp"

namespace hydro::alerts {

struct Time {
  std::int64_t wall_ms = 0;
  int local_minute = 0;  // minutes since local midnight, for quiet hours
};

struct AlarmEvent {
  enum class Kind : std::uint8_t { raised, cleared, acked } kind = Kind::raised;
  std::int64_t alarm_id = 0;
  std::string code;
  std::string message;  // raised only
};

// An alarm open when the rules start (from the core's persisted state).
struct OpenAlarm {
  std::int64_t alarm_id = 0;
  std::string code;
  std::string message;
  std::int64_t raised_at_ms = 0;
  bool acked = false;
};

struct Notification {
  // Stored in the outbox by number: new kinds go at the end.
  enum class Kind : std::uint8_t { raised, repeat, cleared, summary, test, digest } kind =
      Kind::raised;
  std::size_t channel = 0;  // index into AlertsConfig::channels
  std::string key;
  std::int64_t alarm_id = 0;  // 0 for a summary
  std::string code;           // empty for a summary
  Severity severity = Severity::info;
  std::string title;
  std::string message;
  std::int64_t created_ms = 0;
  bool operator==(const Notification&) const = default;
};
const char* to_string(Notification::Kind k);

class Rules {
 public:
  // `reservoir` names this hydrod in every title (mqtt.device_id, which
  // defaults to the instance name).
  Rules(AlertsConfig config, std::string reservoir);

  // Alarms open at startup. Their raise is offered again under the same key
  // (the outbox keeps the first, so a raise a crash cut before the outbox
  // write still goes out, and one already taken not twice); they repeat on
  // the schedule counted from when they were raised.
  std::vector<Notification> restore(const std::vector<OpenAlarm>& open, const Time& t);
  // Alarm raised twice (same id) is de-duplicated; a clear of an alarm never
  // seen raised still goes out (it was raised before a restart).
  std::vector<Notification> on_event(const AlarmEvent& e, const Time& t);
  // Repeats that came due, held alerts at the end of quiet hours, and each
  // channel's summary when its throttle window ends.
  std::vector<Notification> tick(const Time& t);
  // The daily digest of `day` (digest.hpp made its text): info, under the
  // day's key, through the throttle and quiet hours like any alert.
  std::vector<Notification> digest(const Day& day, std::string title, std::string message,
                                   const Time& t);

  // A reload's new config: the open alarms and their repeat schedule stay;
  // a channel keeps its throttle window and held alerts by name; a new one
  // starts afresh, and what a removed one held is dropped.
  void reconfigure(AlertsConfig config);

  [[nodiscard]] bool quiet(const Time& t) const;
  [[nodiscard]] std::size_t held() const;
  [[nodiscard]] std::size_t suppressed(std::size_t channel) const {
    return channels_.at(channel).suppressed;
  }

 private:
  struct Open {
    std::string code;
    std::string message;
    std::int64_t raised_at_ms = 0;
    bool acked = false;
    std::int64_t repeats = 0;  // repeats already due and emitted
  };
  struct ChannelState {
    std::int64_t window_start_ms = -1;  // -1: no window open
    int sent_in_window = 0;
    std::size_t suppressed = 0;
    Severity suppressed_max = Severity::info;
    std::map<std::string, int> suppressed_codes;
    std::vector<Notification> held;  // quiet hours
  };
  Notification make(Notification::Kind kind, std::int64_t id, const Open& a, const Time& t,
                    std::int64_t repeat = 0) const;
  void fan_out(Notification n, const Time& t, std::vector<Notification>& out);
  void pass_throttle(Notification n, const Time& t, std::vector<Notification>& out);
  void close_windows(const Time& t, std::vector<Notification>& out);

  AlertsConfig cfg_;
  std::string reservoir_;
  std::map<std::int64_t, Open> open_;
  std::vector<ChannelState> channels_;
};

}  // namespace hydro::alerts
