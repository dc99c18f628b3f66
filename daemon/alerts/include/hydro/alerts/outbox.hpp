#pragma once
// The on-disk outbox (docs/alerts.md "Delivery"): every alert is stored in
// its own SQLite file in the state directory before it is sent, one row per
// (channel, key), so an alert offered twice (after a restart) is kept once,
// and its state (queued, sent, dropped, rejected) survives a kill -9. Used
// from the delivery thread only, never from the loop.
#include <sqlite3.h>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "hydro/alerts/rules.hpp"

namespace hydro::alerts {

struct OutboxRow {
  std::int64_t id = 0;
  std::string channel;
  Notification n;     // n.channel is not stored: `channel` names it
  std::string state;  // queued | sent | dropped | rejected
  int attempts = 0;
  std::int64_t next_try_ms = 0;
  std::string last_error;
  std::int64_t done_ms = 0;
};

class Outbox {
 public:
  explicit Outbox(const std::string& path);  // throws std::runtime_error
  ~Outbox();
  Outbox(const Outbox&) = delete;
  Outbox& operator=(const Outbox&) = delete;

  // false when (channel, key) is already there: the alert is not sent twice.
  bool add(const std::string& channel, const Notification& n);
  // Queued rows whose next try has come, oldest first.
  std::vector<OutboxRow> due(std::int64_t now_ms, int limit = 50);
  std::optional<std::int64_t> next_try_ms();
  void sent(std::int64_t id, std::int64_t now_ms);
  void retry(std::int64_t id, std::int64_t next_try_ms, const std::string& error);
  // Final: dropped (too old) or rejected (the channel refused its config).
  void finish(std::int64_t id, const std::string& state, std::int64_t now_ms,
              const std::string& error);
  int queued(const std::string& channel);
  void retry_now(const std::string& channel, std::int64_t now_ms);  // its queued rows
  std::vector<OutboxRow> recent(int limit);  // newest first
  std::vector<OutboxRow> queued_rows(int limit);  // oldest first

 private:
  void exec(const char* sql);
  sqlite3* db_ = nullptr;
};

}  // namespace hydro::alerts
