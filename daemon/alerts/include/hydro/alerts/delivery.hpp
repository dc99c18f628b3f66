#pragma once
// The delivery edge: a thread of its own that stores every alert in the
// outbox, then sends it, retrying with backoff (1 s doubling to 5 min)
// until the channel accepts it, across outages and restarts; an alert older
// than max_age_h is dropped with a logged reason, and a channel that
// rejects its configuration (4xx, bad login) is marked and stops being
// tried until hydrod restarts. The loop only hands notifications over
// (submit) and reads the status snapshot: no SQLite, no network on it.
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "hydro/alerts/config.hpp"
#include "hydro/alerts/outbox.hpp"
#include "hydro/alerts/rules.hpp"
#include "hydro/alerts/send.hpp"

namespace hydro::alerts {

struct ChannelStatus {
  std::string name;
  ChannelType type = ChannelType::webhook;
  std::int64_t last_success_ms = 0;  // 0: none since start
  std::int64_t last_error_ms = 0;
  std::string last_error;
  int queued = 0;
  int sent = 0;           // since start
  int dropped = 0;        // since start: older than max_age_h
  bool rejected = false;  // refused its configuration: not retried until restart
};

class Delivery {
 public:
  struct Options {
    int timeout_s = 10;  // one attempt
    std::int64_t backoff_min_ms = 1000;
    std::int64_t backoff_max_ms = 300'000;
  };
  // Called on the delivery thread when a channel rejects its configuration
  // (the app posts it to its loop to raise the channel's alarm).
  using OnRejected = std::function<void(const std::string& channel, const std::string& why)>;

  Delivery(AlertsConfig cfg, std::string reservoir, const std::string& outbox_path, Options options,
           OnRejected on_rejected = {});
  ~Delivery();
  Delivery(const Delivery&) = delete;
  Delivery& operator=(const Delivery&) = delete;

  void submit(std::vector<Notification> ns);
  [[nodiscard]] std::vector<ChannelStatus> status() const;
  // The outbox's newest rows (the thread reads them; blocks the caller).
  std::vector<OutboxRow> recent(int limit);
  // Blocks until everything submitted so far is in the outbox (tests).
  void flush();

 private:
  void run();
  void deliver(OutboxRow& row, std::int64_t now_ms);
  std::size_t channel_index(const std::string& name) const;

  AlertsConfig cfg_;
  std::string reservoir_;
  Options opt_;
  OnRejected on_rejected_;
  Outbox outbox_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::condition_variable done_cv_;
  std::deque<Notification> pending_;
  std::deque<std::function<void()>> calls_;  // run on the thread
  std::vector<ChannelStatus> status_;
  std::uint64_t submitted_ = 0, stored_ = 0;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace hydro::alerts
