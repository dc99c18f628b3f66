#pragma once
// The envelope of a remote command (MQTT `cmd` topic, Blynk control writes),
// checked before it reaches the daemon's dispatcher. Pure: bytes in, verdict
// out. Which commands may come remotely, their fields, ranges and the remote
// dose limits are the dispatcher's, from the one operator-command table
// (hydro/common/operator_commands.hpp); it then applies the core's caps and
// lockouts. This layer only guarantees that nothing oversized, unparsable
// or with an unusable id or ts gets that far.
#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>
#include <deque>
#include <limits>
#include <optional>
#include <string>
#include <string_view>

namespace hydro::telemetry {

inline constexpr std::size_t kMaxCommandBytes = 1024;

struct CommandVerdict {
  nlohmann::json id;                      // the request's id, null if absent or unusable
  std::optional<nlohmann::json> request;  // set when valid: the request in the socket schema, ts removed
  std::optional<double> sent_at_s;        // the optional "ts": Unix time the sender stamped
  std::string error_code;                 // bad_request when invalid
  std::string error_message;
  [[nodiscard]] bool ok() const { return request.has_value(); }
};

CommandVerdict validate_command_text(std::string_view payload);
CommandVerdict validate_command(const nlohmann::json& request);

// How a remote command arrived, as far as its freshness goes.
struct Delivery {
  static constexpr double kLongAgo = std::numeric_limits<double>::infinity();
  explicit Delivery(bool retained_ = false, std::optional<double> sent_at_s_ = std::nullopt,
                    double since_subscribe_s_ = kLongAgo)
      : retained(retained_), sent_at_s(sent_at_s_), since_subscribe_s(since_subscribe_s_) {}
  bool retained;                    // the broker replays it at every subscribe
  std::optional<double> sent_at_s;  // the sender's stamp ("ts"; Blynk writes have none)
  double since_subscribe_s;         // since the edge (re)subscribed
};

// The rules command_staleness applies, with the config keys that set them
// (named in its messages).
struct Freshness {
  double max_age_s;  // a "ts" further than this from now, either way (mqtt.max_command_age_s)
  // A write this soon after (re)subscribing is the server replaying a stored
  // value (Blynk's state sync at connect), not a command meant now. 0 = off
  // (blynk.sync_window_s).
  double sync_window_s = 0;
};

// Why a remote command must not run although it is valid, or nullopt: it
// was retained (the broker replays it at every subscribe), its "ts" is more
// than max_age_s away from now_s (queued during an outage, or a clock far
// off), or it came within sync_window_s of a subscribe. The one guard of
// every remote edge (MQTT cmd, Home Assistant buttons, Blynk controls).
// Pure: the caller passes the clock.
std::optional<std::string> command_staleness(const Delivery& delivery, double now_s,
                                             const Freshness& rules);

// The remote commands that ran lately, by id, so that one delivered twice
// (QoS 1 is at least once; a sender that retries) runs once: at most
// `capacity` ids, each for `window_s` (docs/mqtt.md). Pure: the caller passes
// a monotonic clock.
class RecentCommands {
 public:
  static constexpr std::size_t kCapacity = 256;
  static constexpr double kWindowS = 600;
  explicit RecentCommands(std::size_t capacity = kCapacity, double window_s = kWindowS)
      : capacity_(capacity), window_s_(window_s) {}
  // Whether commands with this id are de-duplicated: a string or integer id,
  // except hydrod's own ha-... and blynk-... ids, which a button sends again
  // at every press.
  [[nodiscard]] static bool deduplicated(const nlohmann::json& id);
  // The reply to a repeated id: a "duplicate" error naming the first one's
  // age, with that one's reply as "original"; nullopt when the id is new (or
  // its window passed).
  [[nodiscard]] std::optional<nlohmann::json> duplicate(const nlohmann::json& id, double now_s);
  // Records a command that reached the daemon, with its reply. Commands the
  // daemon did not understand (bad_request, unknown_command) ran nothing and
  // are not recorded, so a corrected one may reuse the id.
  void ran(const nlohmann::json& id, const nlohmann::json& reply, double now_s);
  [[nodiscard]] std::size_t size() const { return entries_.size(); }

 private:
  void expire(double now_s);
  struct Entry {
    nlohmann::json id;
    nlohmann::json reply;
    double at_s;
  };
  std::size_t capacity_;
  double window_s_;
  std::deque<Entry> entries_;  // oldest first
};

// The outcome counts of the remote commands and the last error, for
// health().commands (and so the State JSON): {"accepted","rejected","last_error"}.
class CommandCounts {
 public:
  void refused(std::string why);               // stopped before the daemon (validation, a guard)
  void answered(const nlohmann::json& reply);  // the daemon's reply
  [[nodiscard]] nlohmann::json health() const;

 private:
  std::int64_t accepted_ = 0;
  std::int64_t rejected_ = 0;
  std::string last_error_;
};

}  // namespace hydro::telemetry
