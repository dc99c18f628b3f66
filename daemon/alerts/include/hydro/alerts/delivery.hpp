#pragma once
// The delivery edge: a thread of its own that stores every alert in the
// outbox, then sends it, retrying with backoff (1 s doubling to 5 min)
// until the channel accepts it, across outages and restarts; an alert older
// than max_age_h is dropped with a logged reason, and a channel that
// rejects its configuration (4xx, bad login) is marked and stops being
// tried until a reload changes it or hydrod restarts. The loop only hands
// notifications over (submit) and reads the status snapshot: no SQLite, no
// network on it.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>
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
  bool rejected = false;  // refused its configuration: not retried until reload or restart
};

// What `hydroctl alerts` lists: the channels, the newest outbox rows and the
// oldest still queued. A snapshot the delivery thread keeps up to date, so
// reading it never waits for a send in progress or touches SQLite.
struct Listing {
  std::vector<ChannelStatus> channels;
  std::vector<OutboxRow> recent;  // newest first
  std::vector<OutboxRow> queued;  // oldest first
};

// One channel's answer to a test notification (`hydroctl alerts test`).
struct TestResult {
  std::string channel;
  ChannelType type = ChannelType::webhook;
  SendResult result;
  std::int64_t elapsed_ms = 0;
};

class Delivery {
 public:
  struct Options {
    int timeout_s = 10;  // one attempt
    // A test's attempt: short, so its reply comes within hydroctl's default
    // 10 s wait even from a receiver that hangs.
    int test_timeout_s = 5;
    std::size_t listed = 20;  // rows of each list in the Listing
    std::int64_t backoff_min_ms = 1000;
    std::int64_t backoff_max_ms = 300'000;
  };
  // Called on the delivery thread when a channel rejects its configuration
  // (the app posts it to its loop to raise the channel's alarm).
  using OnRejected = std::function<void(const std::string& channel, const std::string& why)>;
  // Publishes a Blynk event through the app's Blynk link, waiting at most
  // timeout_s; called on the delivery thread (and a test's). Accepted: the
  // connected broker took it; retry: Blynk is not connected.
  using BlynkSend = std::function<SendResult(const BlynkEvent& e, int timeout_s)>;

  Delivery(AlertsConfig cfg, std::string reservoir, const std::string& outbox_path, Options options,
           OnRejected on_rejected = {}, BlynkSend blynk = {});
  ~Delivery();
  Delivery(const Delivery&) = delete;
  Delivery& operator=(const Delivery&) = delete;

  void submit(std::vector<Notification> ns);
  [[nodiscard]] std::vector<ChannelStatus> status() const;
  [[nodiscard]] Listing listing() const;
  // Sends a test notification through each of `channels` (indices into the
  // config) at once, each on a thread of its own, bypassing the outbox and
  // the rules: a test that cannot go through now is reported, not retried.
  // `done` runs on one of those threads once every attempt has ended, at
  // most test_timeout_s (plus the connect) after the call.
  void test(std::vector<ChannelConfig> channels,
            std::function<void(std::vector<TestResult>)> done);
  // A reload's new config, taken on the delivery thread between two sends.
  // Queued alerts stay: a channel kept by name keeps its rows and counts; a
  // channel whose settings changed is no longer `rejected` and its rows are
  // tried again at once (the mended config may take them); rows of a channel
  // no longer configured are dropped as before.
  void reconfigure(AlertsConfig cfg);
  // Blocks until everything submitted so far is in the outbox (tests).
  void flush();

 private:
  void run();
  void deliver(OutboxRow& row, std::int64_t now_ms);
  std::size_t channel_index(const std::string& name) const;
  void refresh_listing();  // on the delivery thread
  static SendResult send(const ChannelConfig& c, const std::string& reservoir,
                         const Notification& n, int timeout_s, const BlynkSend& blynk);
  void reap_testers(bool all);

  AlertsConfig cfg_;
  std::string reservoir_;
  Options opt_;
  OnRejected on_rejected_;
  BlynkSend blynk_;
  Outbox outbox_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::condition_variable done_cv_;
  std::deque<std::pair<std::string, Notification>> pending_;  // (channel, alert)
  std::vector<std::string> names_;  // the channels as submit() is called (the loop's config)
  std::deque<std::function<void()>> calls_;  // run on the thread
  std::vector<ChannelStatus> status_;
  std::vector<OutboxRow> recent_, queued_;  // the listing's rows
  struct Tester {
    std::thread thread;
    std::shared_ptr<std::atomic<bool>> finished;
  };
  std::vector<Tester> testers_;  // guarded by tester_mu_
  std::mutex tester_mu_;
  std::uint64_t submitted_ = 0, stored_ = 0;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace hydro::alerts
