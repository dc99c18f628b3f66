#pragma once
// hydrod's side of the alerts (docs/alerts.md): the core's alarm events,
// as the executor emits them, and the time go through the pure rules; what
// comes out is handed to the delivery thread, which stores it in the outbox
// before sending. Nothing here touches SQLite or the network on the loop.
#include <nlohmann/json.hpp>

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "hydro/alerts/delivery.hpp"
#include "hydro/alerts/digest.hpp"
#include "hydro/alerts/rules.hpp"
#include "hydro/core/controller.hpp"
#include "hydro/history/query_worker.hpp"

namespace hydro::app {

class AlertService {
 public:
  // `on_rejected` runs on the loop (posted by `post`): a channel refused its
  // configuration.
  using Post = std::function<void(std::function<void()>)>;
  using OnRejected = std::function<void(const std::string& channel, const std::string& why)>;
  // Where the daily digest's figures come from: yesterday's rows through the
  // history's query worker (off the loop; false: its queue is full), the
  // band in force, and the bottles whose size was stated (the controller's
  // bottle tracking).
  struct DigestSources {
    std::function<bool(history::HistoryQuery, history::QueryWorker::Done)> query;
    std::function<alerts::DigestBand()> band;
    std::function<std::vector<alerts::BottleLevel>()> bottles;  // the stated ones
  };
  // `blynk` publishes a Blynk channel's events (through telemetry's link).
  AlertService(const alerts::AlertsConfig& cfg, const std::string& reservoir,
               const std::string& state_dir, Post post, OnRejected on_rejected,
               alerts::Delivery::BlynkSend blynk, DigestSources digest);
  ~AlertService();
  AlertService(const AlertService&) = delete;
  AlertService& operator=(const AlertService&) = delete;

  // The alarms open at start (the core's restored state).
  void restore(const core::PersistentState& state, const core::Now& n);
  // Every event the executor emits; only alarm_raised and alarm_cleared count.
  void on_event(const nlohmann::json& event, const core::Now& n);
  // Repeats, quiet hours, the throttle's summaries, the daily digest when
  // due; acknowledgements seen in the core's open alarms.
  void tick(const core::PersistentState& state, const core::Now& n);
  // A reload's new `alerts` (docs/alerts.md "Reload"): queued alerts and
  // open alarms are kept. Returns the channels whose settings changed or
  // that are gone: their alert_channel_<name> alarm no longer holds.
  std::vector<std::string> reconfigure(const alerts::AlertsConfig& cfg);
  [[nodiscard]] nlohmann::json status_json() const;
  // The `alerts` command's result: status_json() with the outbox's newest
  // rows, the oldest queued and the last test's results.
  [[nodiscard]] nlohmann::json listing_json() const;
  // `alerts_test`: starts a test through `channel`, or every channel, and
  // names them; or says why not (an unknown channel, a test still
  // running). `done` runs on the loop once every attempt has ended.
  struct TestStart {
    std::vector<std::string> channels;
    std::string refused;  // empty: started
  };
  using TestDone = std::function<void(const nlohmann::json& result)>;
  TestStart test(const std::optional<std::string>& channel, TestDone done);
  // Channel alarm code: "alert_channel_<name>".
  static std::string channel_alarm(const std::string& channel);
  // The digest's rows from a `history` reply (doses and minute buckets of
  // readings, docs/socket.md): doses that ran or may have (done, sent,
  // interrupted), readings with their values.
  static alerts::DigestInput digest_rows(const nlohmann::json& history);

 private:
  static alerts::Time time_of(const core::Now& n);
  void start_digest(const core::Now& n);
  void finish_digest(const alerts::Day& day, alerts::DigestInput in, const std::string& error);
  alerts::AlertsConfig cfg_;
  std::string reservoir_;
  DigestSources digest_;
  std::optional<alerts::Day> digest_done_;  // the day its digest was made on
  bool digest_running_ = false;
  core::Now last_now_;
  Post post_;
  alerts::Rules rules_;
  std::unique_ptr<alerts::Delivery> delivery_;
  bool testing_ = false;       // one test at a time: each one notifies a person
  nlohmann::json last_test_;   // null until the first
  // Test results posted from the delivery's threads check it first.
  std::shared_ptr<bool> alive_ = std::make_shared<bool>(true);
};

}  // namespace hydro::app
