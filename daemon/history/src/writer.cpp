#include "hydro/history/writer.hpp"

#include <exception>
#include <utility>

#include "hydro/history/time.hpp"

namespace hydro::history {

using nlohmann::json;

Writer::Writer(std::unique_ptr<History> history, Post post, OnError on_error)
    : history_(std::move(history)),
      path_(history_->path()),
      post_(std::move(post)),
      on_error_(std::move(on_error)),
      next_event_seq_(history_->next_event_seq()),
      next_fill_id_(history_->next_fill_id()),
      thread_([this] { run(); }) {}

Writer::~Writer() {
  {
    std::lock_guard lk(mu_);
    stopping_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

bool Writer::push(const char* what, Op op, bool always) {
  {
    std::lock_guard lk(mu_);
    if (!always && queue_.size() >= kMaxQueued) {
      on_error_(what, std::to_string(kMaxQueued) + " writes already wait for the disk; dropped");
      return false;
    }
    queue_.emplace_back(what, std::move(op));
  }
  cv_.notify_one();
  return true;
}

void Writer::run() {
  for (;;) {
    std::pair<const char*, Op> job;
    {
      std::unique_lock lk(mu_);
      cv_.wait(lk, [&] { return stopping_ || !queue_.empty(); });
      if (queue_.empty()) return;  // stopping, and everything is written
      job = std::move(queue_.front());
      queue_.pop_front();
    }
    // A lock held by another process (an operator's shell, a backup) past
    // the busy timeout: the write is kept and tried again, in order, so a
    // long lock delays the history but loses nothing. A dose's record is
    // not retried (its op reports to the loop, which rejects the dose).
    for (bool waited = false;; waited = true) {  // NOLINT(bugprone-infinite-loop)
      try {
        job.second(*history_);
        set_failing(std::nullopt);
        break;
      } catch (const HistoryError& e) {
        set_failing(e.what());
        if (!e.busy() || stopping()) {
          on_error_(job.first, e.what());
          break;
        }
        if (!waited) on_error_(job.first, std::string(e.what()) + "; waiting for the lock");
      } catch (const std::exception& e) {
        set_failing(e.what());
        on_error_(job.first, e.what());
        break;
      }
    }
  }
}

void Writer::set_failing(std::optional<std::string> why) {
  std::lock_guard lk(mu_);
  failing_ = std::move(why);
}

std::optional<std::string> Writer::failing() const {
  std::lock_guard lk(mu_);
  return failing_;
}

bool Writer::stopping() const {
  std::lock_guard lk(mu_);
  return stopping_;
}

std::size_t Writer::queued() const {
  std::lock_guard lk(mu_);
  return queue_.size();
}

void Writer::after_queued(std::function<void()> done) {
  push("barrier", [this, done = std::move(done)](History&) mutable { post_(std::move(done)); },
       true);
}

void Writer::add_reading(const Reading& reading) {
  push("reading", [reading](History& h) { h.add_reading(reading); });
}

void Writer::flush() {
  push("flush", [](History& h) { h.flush(); });
}

void Writer::alarm_acked(std::int64_t alarm_id, std::int64_t wall_ms, std::string by) {
  push("ack", [=, by = std::move(by)](History& h) { h.alarm_acked(alarm_id, wall_ms, by); });
}

void Writer::dose_pending(const DoseRecord& dose, Recorded done) {
  // The dose's own outcome, not the queue's: its PULSE waits for it.
  auto shared = std::make_shared<Recorded>(std::move(done));
  const bool queued = push("dose pending", [this, dose, shared](History& h) {
    std::string error;
    try {
      h.dose_pending(dose);
      set_failing(std::nullopt);
    } catch (const std::exception& e) {
      error = e.what();
      set_failing(error);
    }
    post_([shared, error = std::move(error)]() mutable { (*shared)(std::move(error)); });
  });
  if (!queued)
    post_([shared] { (*shared)(std::to_string(kMaxQueued) + " history writes already wait"); });
}

void Writer::dose_sent(std::int64_t id, std::int64_t wall_ms) {
  push("dose sent", [=](History& h) { h.dose_sent(id, wall_ms); });
}
void Writer::dose_done(std::int64_t id, std::int64_t wall_ms) {
  push("dose done", [=](History& h) { h.dose_done(id, wall_ms); });
}
void Writer::dose_rejected(std::int64_t id, std::int64_t wall_ms, const std::string& error) {
  push("dose rejected", [=](History& h) { h.dose_rejected(id, wall_ms, error); });
}
void Writer::dose_interrupted(std::int64_t id, std::int64_t wall_ms, const std::string& error) {
  push("dose interrupted", [=](History& h) { h.dose_interrupted(id, wall_ms, error); });
}

void Writer::alarm_raised(std::int64_t id, std::string_view code, std::string_view message,
                          std::int64_t wall_ms) {
  push("alarm", [=, code = std::string(code), message = std::string(message)](History& h) {
    h.alarm_raised(id, code, message, wall_ms);
  });
}

void Writer::alarm_cleared(std::int64_t id, std::int64_t wall_ms, std::string_view reason) {
  push("alarm",
       [=, reason = std::string(reason)](History& h) { h.alarm_cleared(id, wall_ms, reason); });
}

void Writer::cycle_event(std::int64_t wall_ms, std::string_view from, std::string_view to,
                         std::string_view detail) {
  push("cycle", [=, from = std::string(from), to = std::string(to),
                 detail = std::string(detail)](History& h) {
    h.cycle_event(wall_ms, from, to, detail);
  });
}

std::int64_t Writer::fill_started(std::int64_t wall_ms, std::optional<double> start_volume_l,
                                  std::string_view reason) {
  const auto id = next_fill_id_++;
  push("fill", [=, reason = std::string(reason)](History& h) {
    h.fill_started(id, wall_ms, start_volume_l, reason);
  });
  return id;
}

void Writer::fill_finished(std::int64_t fill_id, std::int64_t wall_ms,
                           std::optional<double> end_volume_l, std::string_view outcome) {
  push("fill", [=, outcome = std::string(outcome)](History& h) {
    h.fill_finished(fill_id, wall_ms, end_volume_l, outcome);
  });
}

json Writer::append_event(std::int64_t wall_ms, json event) {
  check_event(event);
  const auto seq = next_event_seq_++;
  event.erase("seq");
  event.erase("time");
  push("event", [=](History& h) { h.append_event(wall_ms, event, seq); });
  event["seq"] = seq;
  event["time"] = iso8601_utc(wall_ms);
  return event;
}

std::vector<json> Writer::events_after(std::int64_t after_seq, std::size_t limit) {
  return call([=](History& h) { return h.events_after(after_seq, limit); });
}

void Writer::save_state(std::string_view key, const json& value) {
  push("save state",
       [key = std::string(key), value](History& h) { h.save_state(key, value); });
}

}  // namespace hydro::history
