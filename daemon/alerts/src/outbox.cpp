#include "hydro/alerts/outbox.hpp"

#include <stdexcept>

namespace hydro::alerts {
namespace {

class Stmt {
 public:
  Stmt(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &s_, nullptr) != SQLITE_OK)
      throw std::runtime_error(std::string("outbox: ") + sqlite3_errmsg(db));
  }
  ~Stmt() { sqlite3_finalize(s_); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;
  Stmt& bind(int i, std::int64_t v) {
    sqlite3_bind_int64(s_, i, v);
    return *this;
  }
  Stmt& bind(int i, const std::string& v) {
    sqlite3_bind_text(s_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
    return *this;
  }
  bool step() {
    const int rc = sqlite3_step(s_);
    if (rc == SQLITE_ROW) return true;
    if (rc != SQLITE_DONE) throw std::runtime_error(std::string("outbox: ") + sqlite3_errmsg(db_));
    return false;
  }
  [[nodiscard]] std::int64_t i64(int c) const { return sqlite3_column_int64(s_, c); }
  [[nodiscard]] std::string text(int c) const {
    const auto* p = sqlite3_column_text(s_, c);
    return p ? std::string(reinterpret_cast<const char*>(p)) : std::string();
  }

 private:
  sqlite3* db_;
  sqlite3_stmt* s_ = nullptr;
};

constexpr const char* kColumns =
    "id, channel, key, kind, alarm_id, code, severity, title, message, created_ms, state, "
    "attempts, next_try_ms, last_error, done_ms";

OutboxRow read_row(const Stmt& s) {
  OutboxRow r;
  r.id = s.i64(0);
  r.channel = s.text(1);
  r.n.key = s.text(2);
  r.n.kind = static_cast<Notification::Kind>(s.i64(3));
  r.n.alarm_id = s.i64(4);
  r.n.code = s.text(5);
  r.n.severity = static_cast<Severity>(s.i64(6));
  r.n.title = s.text(7);
  r.n.message = s.text(8);
  r.n.created_ms = s.i64(9);
  r.state = s.text(10);
  r.attempts = static_cast<int>(s.i64(11));
  r.next_try_ms = s.i64(12);
  r.last_error = s.text(13);
  r.done_ms = s.i64(14);
  return r;
}

}  // namespace

Outbox::Outbox(const std::string& path) {
  if (sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr) !=
      SQLITE_OK) {
    const std::string why = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    throw std::runtime_error("outbox " + path + ": " + why);
  }
  sqlite3_busy_timeout(db_, 2000);
  exec("PRAGMA journal_mode=WAL");
  // FULL: an alert the channel has not taken yet survives a power cut.
  exec("PRAGMA synchronous=FULL");
  exec(R"sql(CREATE TABLE IF NOT EXISTS alerts (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  channel TEXT NOT NULL, key TEXT NOT NULL,
  kind INTEGER NOT NULL, alarm_id INTEGER NOT NULL, code TEXT NOT NULL,
  severity INTEGER NOT NULL, title TEXT NOT NULL, message TEXT NOT NULL,
  created_ms INTEGER NOT NULL,
  state TEXT NOT NULL DEFAULT 'queued',
  attempts INTEGER NOT NULL DEFAULT 0, next_try_ms INTEGER NOT NULL DEFAULT 0,
  last_error TEXT NOT NULL DEFAULT '', done_ms INTEGER NOT NULL DEFAULT 0,
  UNIQUE (channel, key)
))sql");
  exec("CREATE INDEX IF NOT EXISTS alerts_due ON alerts(state, next_try_ms)");
}

Outbox::~Outbox() { sqlite3_close(db_); }

void Outbox::exec(const char* sql) {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    const std::string why = err ? err : "?";
    sqlite3_free(err);
    throw std::runtime_error("outbox: " + why);
  }
}

bool Outbox::add(const std::string& channel, const Notification& n) {
  Stmt s(db_,
         "INSERT OR IGNORE INTO alerts (channel, key, kind, alarm_id, code, severity, title, "
         "message, created_ms) VALUES (?,?,?,?,?,?,?,?,?)");
  s.bind(1, channel).bind(2, n.key).bind(3, static_cast<std::int64_t>(n.kind));
  s.bind(4, n.alarm_id).bind(5, n.code).bind(6, static_cast<std::int64_t>(n.severity));
  s.bind(7, n.title).bind(8, n.message).bind(9, n.created_ms);
  s.step();
  return sqlite3_changes(db_) > 0;
}

std::vector<OutboxRow> Outbox::due(std::int64_t now_ms, int limit) {
  Stmt s(db_, (std::string("SELECT ") + kColumns +
               " FROM alerts WHERE state='queued' AND next_try_ms<=? ORDER BY id LIMIT ?")
                  .c_str());
  s.bind(1, now_ms).bind(2, limit);
  std::vector<OutboxRow> out;
  while (s.step()) out.push_back(read_row(s));
  return out;
}

std::optional<std::int64_t> Outbox::next_try_ms() {
  Stmt c(db_, "SELECT COUNT(*), MIN(next_try_ms) FROM alerts WHERE state='queued'");
  c.step();
  if (c.i64(0) == 0) return std::nullopt;
  return c.i64(1);
}

void Outbox::sent(std::int64_t id, std::int64_t now_ms) {
  Stmt s(db_, "UPDATE alerts SET state='sent', attempts=attempts+1, done_ms=? WHERE id=?");
  s.bind(1, now_ms).bind(2, id).step();
}

void Outbox::retry(std::int64_t id, std::int64_t next_try_ms, const std::string& error) {
  Stmt s(db_, "UPDATE alerts SET attempts=attempts+1, next_try_ms=?, last_error=? WHERE id=?");
  s.bind(1, next_try_ms).bind(2, error).bind(3, id).step();
}

void Outbox::finish(std::int64_t id, const std::string& state, std::int64_t now_ms,
                    const std::string& error) {
  Stmt s(db_, "UPDATE alerts SET state=?, done_ms=?, last_error=? WHERE id=?");
  s.bind(1, state).bind(2, now_ms).bind(3, error).bind(4, id).step();
}

int Outbox::queued(const std::string& channel) {
  Stmt s(db_, "SELECT COUNT(*) FROM alerts WHERE state='queued' AND channel=?");
  s.bind(1, channel).step();
  return static_cast<int>(s.i64(0));
}

void Outbox::retry_now(const std::string& channel, std::int64_t now_ms) {
  Stmt s(db_, "UPDATE alerts SET next_try_ms=? WHERE state='queued' AND channel=?");
  s.bind(1, now_ms).bind(2, channel).step();
}

std::vector<OutboxRow> Outbox::recent(int limit) {
  Stmt s(db_,
         (std::string("SELECT ") + kColumns + " FROM alerts ORDER BY id DESC LIMIT ?").c_str());
  s.bind(1, limit);
  std::vector<OutboxRow> out;
  while (s.step()) out.push_back(read_row(s));
  return out;
}

std::vector<OutboxRow> Outbox::queued_rows(int limit) {
  Stmt s(db_, (std::string("SELECT ") + kColumns +
               " FROM alerts WHERE state='queued' ORDER BY id LIMIT ?")
                  .c_str());
  s.bind(1, limit);
  std::vector<OutboxRow> out;
  while (s.step()) out.push_back(read_row(s));
  return out;
}

}  // namespace hydro::alerts
