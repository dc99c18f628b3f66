#include "hydro/alerts/delivery.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <future>

namespace hydro::alerts {
namespace {

std::int64_t wall_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace

Delivery::Delivery(AlertsConfig cfg, std::string reservoir, const std::string& outbox_path,
                   Options options, OnRejected on_rejected, BlynkSend blynk)
    : cfg_(std::move(cfg)),
      reservoir_(std::move(reservoir)),
      opt_(options),
      on_rejected_(std::move(on_rejected)),
      blynk_(std::move(blynk)),
      outbox_(outbox_path) {
  for (const auto& c : cfg_.channels) {
    names_.push_back(c.name);
    ChannelStatus s;
    s.name = c.name;
    s.type = c.type;
    s.queued = outbox_.queued(c.name);
    status_.push_back(std::move(s));
  }
  refresh_listing();
  thread_ = std::thread([this] { run(); });
}

Delivery::~Delivery() {
  reap_testers(true);
  {
    std::lock_guard lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void Delivery::submit(std::vector<Notification> ns) {
  if (ns.empty()) return;
  {
    std::lock_guard lock(mu_);
    // Named now: the index is into the config the rules had when they made
    // it, which a reload may change before the thread stores it.
    for (auto& n : ns) {
      if (n.channel >= names_.size()) continue;
      pending_.emplace_back(names_[n.channel], std::move(n));
      ++submitted_;
    }
  }
  cv_.notify_all();
}

std::vector<ChannelStatus> Delivery::status() const {
  std::lock_guard lock(mu_);
  return status_;
}

Listing Delivery::listing() const {
  std::lock_guard lock(mu_);
  return {status_, recent_, queued_};
}

void Delivery::refresh_listing() {
  const auto n = static_cast<int>(opt_.listed);
  auto recent = outbox_.recent(n);
  auto queued = outbox_.queued_rows(n);
  std::lock_guard lock(mu_);
  recent_ = std::move(recent);
  queued_ = std::move(queued);
}

void Delivery::reap_testers(bool all) {
  std::lock_guard lock(tester_mu_);
  std::erase_if(testers_, [all](Tester& t) {
    if (!all && !*t.finished) return false;
    t.thread.join();
    return true;
  });
}

void Delivery::reconfigure(AlertsConfig cfg) {
  {
    std::lock_guard lock(mu_);
    names_.clear();
    for (const auto& c : cfg.channels) names_.push_back(c.name);
    calls_.push_back([this, cfg = std::move(cfg)]() mutable {
      const auto now = wall_ms();
      std::vector<ChannelStatus> status;
      for (const auto& c : cfg.channels) {
        const auto old = channel_index(c.name);
        const bool kept = old < cfg_.channels.size();
        ChannelStatus s;
        {
          std::lock_guard l(mu_);
          if (kept) s = status_[old];
        }
        s.name = c.name;
        s.type = c.type;
        if (!kept || !(cfg_.channels[old] == c)) {
          s.rejected = false;
          outbox_.retry_now(c.name, now);
        }
        s.queued = outbox_.queued(c.name);
        status.push_back(std::move(s));
      }
      std::lock_guard l(mu_);
      cfg_ = std::move(cfg);
      status_ = std::move(status);
    });
  }
  cv_.notify_all();
}

void Delivery::test(std::vector<ChannelConfig> targets,
                    std::function<void(std::vector<TestResult>)> done) {
  reap_testers(false);
  auto finished = std::make_shared<std::atomic<bool>>(false);
  std::thread t([targets = std::move(targets), done = std::move(done), finished,
                 reservoir = reservoir_, timeout_s = opt_.test_timeout_s, blynk = blynk_] {
    const auto now = wall_ms();
    Notification n;
    n.kind = Notification::Kind::test;
    n.key = "test." + std::to_string(now);
    n.severity = Severity::info;
    n.title = reservoir + ": test alert";
    n.message = "A test notification from hydrod " + reservoir +
                " (hydroctl alerts test): this channel works.";
    n.created_ms = now;
    // At once, so one channel that hangs does not hold the others' answers.
    std::vector<std::future<TestResult>> attempts;
    for (const auto& c : targets)
      attempts.push_back(std::async(std::launch::async, [&c, &reservoir, &blynk, n, timeout_s] {
        const auto start = wall_ms();
        auto r = send(c, reservoir, n, timeout_s, blynk);
        return TestResult{c.name, c.type, std::move(r), wall_ms() - start};
      }));
    std::vector<TestResult> results;
    for (auto& a : attempts) {
      results.push_back(a.get());
      const auto& r = results.back();
      spdlog::info("alert test to {}: {} ({})", r.channel, to_string(r.result.outcome),
                   r.result.detail);
    }
    done(std::move(results));
    *finished = true;
  });
  std::lock_guard lock(tester_mu_);
  testers_.push_back({std::move(t), std::move(finished)});
}

SendResult Delivery::send(const ChannelConfig& c, const std::string& reservoir,
                          const Notification& n, int timeout_s, const BlynkSend& blynk) {
  if (c.type != ChannelType::blynk) return send_alert(c, reservoir, n, wall_ms(), timeout_s);
  if (!blynk) return {SendResult::Outcome::rejected, "blynk is not enabled (blynk.enabled)"};
  return blynk(blynk_event(n), timeout_s);
}

void Delivery::flush() {
  std::unique_lock lock(mu_);
  const auto want = submitted_;
  done_cv_.wait(lock, [&] { return stored_ >= want || stop_; });
}

std::size_t Delivery::channel_index(const std::string& name) const {
  for (std::size_t i = 0; i < cfg_.channels.size(); ++i)
    if (cfg_.channels[i].name == name) return i;
  return cfg_.channels.size();
}

void Delivery::deliver(OutboxRow& row, std::int64_t now_ms) {
  const auto i = channel_index(row.channel);
  if (i == cfg_.channels.size()) {
    outbox_.finish(row.id, "dropped", now_ms, "channel no longer configured");
    spdlog::warn("alert {} to {} dropped: the channel is no longer configured", row.n.key,
                 row.channel);
    return;
  }
  const auto max_age_ms = static_cast<std::int64_t>(cfg_.max_age_h * 3'600'000);
  if (now_ms - row.n.created_ms > max_age_ms) {
    const std::string why = "not delivered within max_age_h (" + row.last_error + ")";
    outbox_.finish(row.id, "dropped", now_ms, why);
    spdlog::warn("alert {} to {} dropped after {} attempts: {}", row.n.key, row.channel,
                 row.attempts, why);
    std::lock_guard lock(mu_);
    ++status_[i].dropped;
    --status_[i].queued;
    return;
  }
  {
    std::lock_guard lock(mu_);
    if (status_[i].rejected) {
      // Held, not sent: it goes out after a restart with a mended config,
      // or is dropped at max_age_h.
      outbox_.retry(row.id, now_ms + opt_.backoff_max_ms, row.last_error);
      return;
    }
  }
  const auto r = send(cfg_.channels[i], reservoir_, row.n, opt_.timeout_s, blynk_);
  const auto done_ms = wall_ms();
  std::lock_guard lock(mu_);
  auto& s = status_[i];
  switch (r.outcome) {
    case SendResult::Outcome::accepted:
      outbox_.sent(row.id, done_ms);
      s.last_success_ms = done_ms;
      ++s.sent;
      --s.queued;
      spdlog::info("alert {} sent to {} ({})", row.n.key, row.channel, r.detail);
      break;
    case SendResult::Outcome::retry: {
      const auto shift = std::min(row.attempts, 20);
      const auto backoff = std::min(opt_.backoff_max_ms, opt_.backoff_min_ms << shift);
      outbox_.retry(row.id, done_ms + backoff, r.detail);
      s.last_error = r.detail;
      s.last_error_ms = done_ms;
      spdlog::warn("alert {} to {} not delivered ({}); next try in {} s", row.n.key, row.channel,
                   r.detail, backoff / 1000);
      break;
    }
    case SendResult::Outcome::rejected:
      outbox_.retry(row.id, done_ms + opt_.backoff_max_ms, r.detail);
      s.last_error = r.detail;
      s.last_error_ms = done_ms;
      s.rejected = true;
      spdlog::error("alert channel {} rejects its configuration ({}): not retried until a reload changes it, or a restart",
                    row.channel, r.detail);
      if (on_rejected_) on_rejected_(row.channel, r.detail);
      break;
  }
}

void Delivery::run() {
  std::unique_lock lock(mu_);
  while (!stop_) {
    auto batch = std::exchange(pending_, {});
    auto calls = std::exchange(calls_, {});
    lock.unlock();
    try {
      for (auto& call : calls) call();
      for (auto& [name, n] : batch) {
        if (outbox_.add(name, n)) {
          std::lock_guard l(mu_);
          if (const auto i = channel_index(name); i < status_.size()) ++status_[i].queued;
        }
      }
      if (!batch.empty()) refresh_listing();
      {
        std::lock_guard l(mu_);
        stored_ += batch.size();
      }
      done_cv_.notify_all();
      const auto now = wall_ms();
      for (auto& row : outbox_.due(now)) {
        deliver(row, now);
        refresh_listing();
        std::lock_guard l(mu_);
        if (stop_ || !pending_.empty() || !calls_.empty()) break;
      }
    } catch (const std::exception& e) {
      // A full disk or a locked file: logged, tried again on the next turn.
      spdlog::error("alerts outbox: {}", e.what());
    }
    std::optional<std::int64_t> next;
    try {
      next = outbox_.next_try_ms();
    } catch (const std::exception&) {
    }
    lock.lock();
    if (stop_ || !pending_.empty() || !calls_.empty()) continue;
    // A minute at most: max_age_h is checked even when nothing comes due.
    auto wait_ms = next ? std::clamp<std::int64_t>(*next - wall_ms(), 0, 60'000) : 60'000;
    if (wait_ms > 0)
      cv_.wait_for(lock, std::chrono::milliseconds(wait_ms),
                   [&] { return stop_ || !pending_.empty() || !calls_.empty(); });
  }
}

}  // namespace hydro::alerts
