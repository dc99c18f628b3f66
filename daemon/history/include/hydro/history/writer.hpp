#pragma once
// hydrod's history writes, off the control loop. Every write is a durable
// SQLite transaction (synchronous=FULL): a fsync that costs 10-20 ms on an
// SD card, and up to the busy timeout when another process (an operator's
// sqlite3 shell, a backup) holds the write lock. On the loop, 1,500 MQTT
// commands or a shell's `BEGIN IMMEDIATE` stalled PINGs past the firmware's
// 5 s host timeout. So the loop only queues writes here, and one thread of
// this writer's own carries them out in order, on the History it owns.
//
// What the loop needs back, it gets without waiting: event seqs and fill ids
// are allocated here, from the database's own counters read at start-up, so
// they are the ones the rows get. What must be on disk before the loop goes
// on (a dose before its PULSE, buffered readings before a query on another
// connection) is asked for with a callback, which `post` runs on the loop
// once the write is done. Writes are carried out in the order they were
// queued, so a callback also means everything queued before it is written.
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <type_traits>

#include "hydro/history/history.hpp"
#include "hydro/history/journal.hpp"

namespace hydro::history {

class Writer final : public Journal {
 public:
  // Runs a callback on the owner's loop (asio::post in hydrod).
  using Post = std::function<void(std::function<void()>)>;
  // A write that failed, on the writer thread: what it was and why. The
  // daemon logs it; the loop goes on (record.hpp's rule).
  using OnError = std::function<void(const char* what, const std::string& error)>;
  // Writes waiting beyond this are refused (a dead disk must not grow the
  // queue without bound): logged through OnError, and a dose is rejected.
  static constexpr std::size_t kMaxQueued = 20000;

  Writer(std::unique_ptr<History> history, Post post, OnError on_error);
  // Carries out every queued write (each bounded by SQLite's busy timeout),
  // then stops the thread; the History flushes its buffered readings.
  ~Writer() override;
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  [[nodiscard]] const std::string& path() const { return path_; }

  // Runs `f(History&)` on the writer thread, after everything queued, and
  // waits for its result (exceptions are rethrown here). Blocks the caller:
  // for start-up and tools only, never from the running loop.
  template <class F>
  auto call(F f) -> std::invoke_result_t<F, History&> {
    using R = std::invoke_result_t<F, History&>;
    std::packaged_task<R(History&)> task(std::move(f));
    auto result = task.get_future();
    push("call", [&task](History& h) { task(h); }, true);
    return result.get();
  }

  // `done` runs on the loop once everything queued before it is written
  // (successfully or not).
  void after_queued(std::function<void()> done);

  // ---- readings, buffered by History and written in batches ----
  void add_reading(const Reading& reading);
  void flush();
  void alarm_acked(std::int64_t alarm_id, std::int64_t wall_ms, std::string by);

  // ---- Journal ----
  void dose_pending(const DoseRecord& dose, Recorded done) override;
  void dose_sent(std::int64_t dose_id, std::int64_t wall_ms) override;
  void dose_done(std::int64_t dose_id, std::int64_t wall_ms) override;
  void dose_rejected(std::int64_t dose_id, std::int64_t wall_ms, const std::string& error) override;
  void dose_interrupted(std::int64_t dose_id, std::int64_t wall_ms,
                        const std::string& error) override;
  void alarm_raised(std::int64_t alarm_id, std::string_view code, std::string_view message,
                    std::int64_t wall_ms) override;
  void alarm_cleared(std::int64_t alarm_id, std::int64_t wall_ms, std::string_view reason) override;
  void cycle_event(std::int64_t wall_ms, std::string_view from_state, std::string_view to_state,
                   std::string_view detail) override;
  // The id the row gets, allocated at once.
  std::int64_t fill_started(std::int64_t wall_ms, std::optional<double> start_volume_l,
                            std::string_view reason) override;
  void fill_finished(std::int64_t fill_id, std::int64_t wall_ms,
                     std::optional<double> end_volume_l, std::string_view outcome) override;
  // The event as it will be stored, with its seq and time, at once. Throws
  // HistoryError (here, on the loop) for an event that is not an object with
  // a string "type", as History does.
  nlohmann::json append_event(std::int64_t wall_ms, nlohmann::json event) override;
  // Blocks (call()): read at start-up only, to replay events to MQTT.
  std::vector<nlohmann::json> events_after(std::int64_t after_seq, std::size_t limit) override;
  void save_state(std::string_view key, const nlohmann::json& value) override;

  // Writes queued and not yet carried out (tests, the status benchmark).
  [[nodiscard]] std::size_t queued() const;
  // Why the last write failed, while no write has succeeded since: a locked
  // database or a full disk. A dose is refused at once then, instead of
  // being answered before its record fails (an MQTT reply cannot wait).
  [[nodiscard]] std::optional<std::string> failing() const;

 private:
  using Op = std::function<void(History&)>;
  // False when the queue is full (the write is dropped and reported);
  // `always` ops (call, barriers) are queued regardless.
  bool push(const char* what, Op op, bool always = false);
  void run();
  [[nodiscard]] bool stopping() const;
  void set_failing(std::optional<std::string> why);

  std::unique_ptr<History> history_;
  std::string path_;
  Post post_;
  OnError on_error_;
  std::int64_t next_event_seq_ = 1;
  std::int64_t next_fill_id_ = 1;

  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::pair<const char*, Op>> queue_;
  std::optional<std::string> failing_;
  bool stopping_ = false;
  std::thread thread_;
};

}  // namespace hydro::history
