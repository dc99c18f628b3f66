#pragma once
// Runs `history` queries on a thread of its own, on its own connection to
// the database (WAL lets it read while the daemon writes). A query over a
// week of readings takes seconds on a Pi; on the control loop it held up
// PINGs until the firmware's 5 s host timeout cut a running water dose.
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "hydro/history/history.hpp"

namespace hydro::history {

class QueryWorker {
 public:
  // Called on the worker thread: the result, or an empty result and the
  // HistoryError's message. The caller posts it back to its own loop.
  using Done = std::function<void(nlohmann::json result, std::string error)>;

  QueryWorker(std::string db_path, std::size_t max_queued);
  // Finishes the query running; the queued ones are dropped unanswered.
  ~QueryWorker();
  QueryWorker(const QueryWorker&) = delete;
  QueryWorker& operator=(const QueryWorker&) = delete;

  // False (and `done` not called) when max_queued queries already wait.
  bool submit(HistoryQuery query, Done done);
  [[nodiscard]] std::size_t max_queued() const { return max_queued_; }

 private:
  void run();

  std::string path_;
  std::size_t max_queued_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::pair<HistoryQuery, Done>> queue_;
  bool stopping_ = false;
  std::thread thread_;
};

}  // namespace hydro::history
