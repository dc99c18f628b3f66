#include "hydro/history/history.hpp"

#include <algorithm>
#include <utility>

#include "hydro/common/json_text.hpp"
#include "hydro/history/time.hpp"
#include "impl.hpp"
#include "retention.hpp"

namespace hydro::history {

using nlohmann::json;

namespace {

// Index i holds the SQL that takes the schema from version i to i + 1. Never
// edit a shipped entry: append a new one, so every existing file migrates.
constexpr const char* kMigrations[] = {
    R"sql(
CREATE TABLE readings (
  id INTEGER PRIMARY KEY,
  t_ms INTEGER NOT NULL,
  ph REAL, tds_ppm REAL, temperature_c REAL, volume_l REAL,
  ph_adc INTEGER, tds_adc INTEGER, temp_adc INTEGER, echo_us INTEGER,
  faults TEXT NOT NULL DEFAULT ''
);
CREATE INDEX readings_t ON readings(t_ms);
CREATE TABLE doses (
  id INTEGER PRIMARY KEY,
  pump TEXT NOT NULL,
  pulse_ms INTEGER NOT NULL,
  volume_ml REAL NOT NULL,
  reason TEXT NOT NULL,
  state TEXT NOT NULL CHECK (state IN ('pending','sent','done','rejected','interrupted')),
  created_ms INTEGER NOT NULL,
  sent_ms INTEGER, finished_ms INTEGER,
  error TEXT NOT NULL DEFAULT ''
);
CREATE INDEX doses_created ON doses(created_ms);
CREATE INDEX doses_open ON doses(state) WHERE state IN ('pending','sent');
CREATE TABLE cycles (
  id INTEGER PRIMARY KEY,
  t_ms INTEGER NOT NULL,
  from_state TEXT NOT NULL, to_state TEXT NOT NULL, detail TEXT NOT NULL
);
CREATE INDEX cycles_t ON cycles(t_ms);
CREATE TABLE alarms (
  id INTEGER PRIMARY KEY,
  code TEXT NOT NULL, message TEXT NOT NULL,
  raised_ms INTEGER NOT NULL,
  cleared_ms INTEGER, cleared_reason TEXT,
  acked_ms INTEGER, acked_by TEXT
);
CREATE INDEX alarms_raised ON alarms(raised_ms);
CREATE TABLE fills (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  started_ms INTEGER NOT NULL, finished_ms INTEGER,
  start_volume_l REAL, end_volume_l REAL,
  outcome TEXT NOT NULL DEFAULT 'running',
  reason TEXT NOT NULL
);
CREATE INDEX fills_started ON fills(started_ms);
-- AUTOINCREMENT: seq is never reused, even after the newest rows are deleted,
-- so telemetry consumers can dedupe on it across restarts.
CREATE TABLE events (
  seq INTEGER PRIMARY KEY AUTOINCREMENT,
  t_ms INTEGER NOT NULL,
  type TEXT NOT NULL,
  body TEXT NOT NULL
);
CREATE INDEX events_t ON events(t_ms);
CREATE TABLE kv (
  key TEXT PRIMARY KEY,
  value TEXT NOT NULL,
  updated_ms INTEGER NOT NULL
);
)sql",
};
static_assert(std::size(kMigrations) == History::kSchemaVersion);

std::string join_faults(const std::vector<std::string>& faults) {
  std::string out;
  for (const auto& f : faults) {
    if (!out.empty()) out += ',';
    out += f;
  }
  return out;
}

}  // namespace

Impl::Impl(HistoryConfig c, const std::string& state_dir)
    : cfg(std::move(c)), db(history_db_path(cfg, state_dir)) {
  // WAL: readers (hydroctl's queries through the daemon, an operator's sqlite3
  // shell) never block the writer, and a commit appends to one file instead
  // of rewriting pages twice. This is also the first statement that reads the
  // file, so a file that is not a database fails here, by name.
  {
    sql::Stmt mode(db, "PRAGMA journal_mode=WAL");
    if (!mode.step() || mode.text(0) != "wal") {
      throw HistoryError("history database " + db.path() +
                         ": cannot switch to WAL mode (is the directory writable?)");
    }
  }
  // NORMAL: commits do not fsync; the WAL is synced at checkpoints. A power
  // cut can lose the last unsynced commits but never corrupts the file. Only
  // buffered readings rely on this; see durable().
  db.exec("PRAGMA synchronous=NORMAL");
  migrate();
}

void Impl::migrate() {
  db.exec("CREATE TABLE IF NOT EXISTS schema_version (version INTEGER NOT NULL)");
  std::int64_t version = 0;
  {
    sql::Stmt q(db, "SELECT COALESCE(MAX(version), 0) FROM schema_version");
    if (q.step()) version = q.int64(0);
  }
  if (version > History::kSchemaVersion) {
    throw HistoryError("history database " + db.path() + ": schema version " +
                       std::to_string(version) + " is newer than this hydrod supports (" +
                       std::to_string(History::kSchemaVersion) + ")");
  }
  for (auto v = version; v < History::kSchemaVersion; ++v) {
    sql::Transaction tx(db);
    db.exec(kMigrations[v]);
    sql::Stmt(db, "DELETE FROM schema_version").run();
    sql::Stmt(db, "INSERT INTO schema_version(version) VALUES (?)").bind(1, v + 1).run();
    tx.commit();
  }
}

void Impl::flush() {
  if (buffer.empty()) return;
  try {
    sql::Transaction tx(db);
    sql::Stmt ins(db,
                  "INSERT INTO readings(t_ms, ph, tds_ppm, temperature_c, volume_l, ph_adc, "
                  "tds_adc, temp_adc, echo_us, faults) VALUES (?,?,?,?,?,?,?,?,?,?)");
    for (const auto& r : buffer) {
      ins.bind(1, r.wall_ms).bind(2, r.ph).bind(3, r.tds_ppm).bind(4, r.temperature_c);
      ins.bind(5, r.volume_l).bind(6, r.ph_adc).bind(7, r.tds_adc).bind(8, r.temp_adc);
      ins.bind(9, r.echo_us).bind(10, join_faults(r.faults));
      ins.run();
    }
    tx.commit();
    buffer.clear();
  } catch (const HistoryError&) {
    // Keep the batch for the next attempt (a lock held by an operator's shell
    // passes), but bounded: a dead disk must not exhaust the Pi's memory.
    const auto cap = static_cast<std::size_t>(cfg.batch_rows) * 10;
    if (buffer.size() > cap) {
      buffer.erase(buffer.begin(),
                   buffer.begin() + static_cast<std::ptrdiff_t>(buffer.size() - cap));
    }
    throw;
  }
}

History::History(HistoryConfig config, const std::string& state_dir)
    : impl_(std::make_unique<Impl>(std::move(config), state_dir)) {}

History::~History() {
  try {
    impl_->flush();
  } catch (const HistoryError&) {
    // Destructors must not throw; the app has logged earlier flush failures.
  }
}

const std::string& History::path() const { return impl_->db.path(); }
const HistoryConfig& History::config() const { return impl_->cfg; }

void History::add_reading(const Reading& reading) {
  impl_->buffer.push_back(reading);
  if (impl_->buffer.size() >= static_cast<std::size_t>(impl_->cfg.batch_rows)) impl_->flush();
}
void History::flush() { impl_->flush(); }
std::size_t History::buffered_readings() const { return impl_->buffer.size(); }

void History::dose_pending(const DoseRecord& d) {
  if (d.state != DoseState::pending) {
    throw HistoryError("dose " + std::to_string(d.id) + ": must be recorded as pending, not " +
                       to_string(d.state));
  }
  impl_->durable([&] {
    sql::Stmt(impl_->db,
              "INSERT INTO doses(id, pump, pulse_ms, volume_ml, reason, state, created_ms) "
              "VALUES (?,?,?,?,?,'pending',?)")
        .bind(1, d.id)
        .bind(2, d.pump)
        .bind(3, d.pulse_ms)
        .bind(4, d.volume_ml)
        .bind(5, d.reason)
        .bind(6, d.created_ms)
        .run();
  });
}

void History::dose_pending(const DoseRecord& d, Recorded done) {
  std::string error;
  try {
    dose_pending(d);
  } catch (const HistoryError& e) {
    error = e.what();
  }
  done(std::move(error));
}

void Impl::dose_transition(std::int64_t id, DoseState to, std::int64_t wall_ms,
                           std::string_view error) {
  const char* time_col = to == DoseState::sent ? "sent_ms" : "finished_ms";
  const char* from = to == DoseState::sent ? "('pending')" : "('pending','sent')";
  durable([&] {
    sql::Stmt up(db, std::string("UPDATE doses SET state=?, ") + time_col +
                         "=?, error=? WHERE id=? AND state IN " + from);
    up.bind(1, to_string(to)).bind(2, wall_ms).bind(3, error).bind(4, id).run();
    if (db.changes() == 1) return;
    sql::Stmt cur(db, "SELECT state FROM doses WHERE id=?");
    cur.bind(1, id);
    throw HistoryError("dose " + std::to_string(id) + ": cannot mark " + to_string(to) + ": " +
                       (cur.step() ? "it is already " + cur.text(0) : std::string("no such dose")));
  });
}

void History::dose_sent(std::int64_t id, std::int64_t wall_ms) {
  impl_->dose_transition(id, DoseState::sent, wall_ms, "");
}
void History::dose_done(std::int64_t id, std::int64_t wall_ms) {
  impl_->dose_transition(id, DoseState::done, wall_ms, "");
}
void History::dose_rejected(std::int64_t id, std::int64_t wall_ms, const std::string& error) {
  impl_->dose_transition(id, DoseState::rejected, wall_ms, error);
}
void History::dose_interrupted(std::int64_t id, std::int64_t wall_ms, const std::string& error) {
  impl_->dose_transition(id, DoseState::interrupted, wall_ms, error);
}

std::vector<DoseRecord> History::recover_interrupted(std::int64_t wall_ms) {
  std::vector<DoseRecord> out;
  impl_->durable([&] {
    sql::Stmt q(impl_->db, std::string(kDoseSelect) +
                               " WHERE state IN ('pending','sent') ORDER BY id");
    while (q.step()) out.push_back(read_dose(q));
    sql::Stmt up(impl_->db,
                 "UPDATE doses SET state='interrupted', finished_ms=?, error=? WHERE id=?");
    for (auto& d : out) {
      d.error = std::string("hydrod stopped before the dose was confirmed (it was ") +
                to_string(d.state) + ")";
      up.bind(1, wall_ms).bind(2, d.error).bind(3, d.id).run();
      d.state = DoseState::interrupted;
      d.finished_ms = wall_ms;
    }
    sql::Stmt(impl_->db,
              "UPDATE fills SET outcome='interrupted', finished_ms=? WHERE outcome='running'")
        .bind(1, wall_ms)
        .run();
  });
  return out;
}

std::optional<DoseRecord> History::dose(std::int64_t dose_id) {
  sql::Stmt q(impl_->db, std::string(kDoseSelect) + " WHERE id=?");
  q.bind(1, dose_id);
  if (!q.step()) return std::nullopt;
  return read_dose(q);
}

std::int64_t History::max_event_seq() {
  sql::Stmt q(impl_->db, "SELECT COALESCE(MAX(seq), 0) FROM events");
  return q.step() ? q.int64(0) : 0;
}

namespace {
std::int64_t next_id(sql::Db& db, const char* table) {
  sql::Stmt q(db, "SELECT seq FROM sqlite_sequence WHERE name=?");
  q.bind(1, table);
  return (q.step() ? q.int64(0) : 0) + 1;
}
}  // namespace

std::int64_t History::next_event_seq() { return next_id(impl_->db, "events"); }
std::int64_t History::next_fill_id() { return next_id(impl_->db, "fills"); }

std::int64_t History::max_dose_id() {
  sql::Stmt q(impl_->db, "SELECT COALESCE(MAX(id), 0) FROM doses");
  return q.step() ? q.int64(0) : 0;
}

void History::alarm_raised(std::int64_t id, std::string_view code, std::string_view message,
                           std::int64_t wall_ms) {
  impl_->durable([&] {
    sql::Stmt(impl_->db, "INSERT INTO alarms(id, code, message, raised_ms) VALUES (?,?,?,?)")
        .bind(1, id)
        .bind(2, code)
        .bind(3, message)
        .bind(4, wall_ms)
        .run();
  });
}

void Impl::alarm_update(std::int64_t id, const char* what, const char* sql_text,
                        std::int64_t wall_ms, std::string_view text) {
  durable([&] {
    sql::Stmt(db, sql_text).bind(1, wall_ms).bind(2, text).bind(3, id).run();
    if (db.changes() != 1) {
      throw HistoryError("alarm " + std::to_string(id) + ": cannot mark " + what +
                         ": no such alarm, or already " + what);
    }
  });
}

void History::alarm_cleared(std::int64_t id, std::int64_t wall_ms, std::string_view reason) {
  impl_->alarm_update(id, "cleared",
                      "UPDATE alarms SET cleared_ms=?, cleared_reason=? "
                      "WHERE id=? AND cleared_ms IS NULL",
                      wall_ms, reason);
}
void History::alarm_acked(std::int64_t id, std::int64_t wall_ms, std::string_view by) {
  impl_->alarm_update(id, "acked",
                      "UPDATE alarms SET acked_ms=?, acked_by=? WHERE id=? AND acked_ms IS NULL",
                      wall_ms, by);
}

void History::cycle_event(std::int64_t wall_ms, std::string_view from_state,
                          std::string_view to_state, std::string_view detail) {
  impl_->durable([&] {
    sql::Stmt(impl_->db, "INSERT INTO cycles(t_ms, from_state, to_state, detail) VALUES (?,?,?,?)")
        .bind(1, wall_ms)
        .bind(2, from_state)
        .bind(3, to_state)
        .bind(4, detail)
        .run();
  });
}

std::int64_t History::fill_started(std::int64_t wall_ms, std::optional<double> start_volume_l,
                                   std::string_view reason) {
  const auto id = next_fill_id();
  fill_started(id, wall_ms, start_volume_l, reason);
  return id;
}

void History::fill_started(std::int64_t id, std::int64_t wall_ms,
                           std::optional<double> start_volume_l, std::string_view reason) {
  impl_->durable([&] {
    sql::Stmt(impl_->db,
              "INSERT INTO fills(id, started_ms, start_volume_l, reason) VALUES (?,?,?,?)")
        .bind(1, id)
        .bind(2, wall_ms)
        .bind(3, start_volume_l)
        .bind(4, reason)
        .run();
  });
}

void History::fill_finished(std::int64_t fill_id, std::int64_t wall_ms,
                            std::optional<double> end_volume_l, std::string_view outcome) {
  // core::FillOutcome's names (history does not link the core; FillOutcomes
  // test in tests/app keeps them in step) and "interrupted".
  static constexpr std::string_view kOutcomes[] = {"target_reached", "timeout", "no_rise",
                                                   "hourly_limit",   "capacity", "stopped",
                                                   "interrupted"};
  if (std::find(std::begin(kOutcomes), std::end(kOutcomes), outcome) == std::end(kOutcomes)) {
    throw HistoryError("fill " + std::to_string(fill_id) + ": unknown outcome '" +
                       std::string(outcome) + "'");
  }
  impl_->durable([&] {
    sql::Stmt(impl_->db,
              "UPDATE fills SET finished_ms=?, end_volume_l=?, outcome=? "
              "WHERE id=? AND outcome='running'")
        .bind(1, wall_ms)
        .bind(2, end_volume_l)
        .bind(3, outcome)
        .bind(4, fill_id)
        .run();
    if (impl_->db.changes() != 1) {
      throw HistoryError("fill " + std::to_string(fill_id) + ": no such running fill");
    }
  });
}

void check_event(const json& event) {
  if (!event.is_object() || !event.contains("type") || !event["type"].is_string() ||
      event["type"].get_ref<const std::string&>().empty()) {
    throw HistoryError("event must be a JSON object with a non-empty string \"type\"");
  }
}

json History::append_event(std::int64_t wall_ms, json event) {
  return append_event(wall_ms, std::move(event), next_event_seq());
}

json History::append_event(std::int64_t wall_ms, json event, std::int64_t seq) {
  check_event(event);
  // seq and time come from the columns, so the stored body cannot disagree.
  event.erase("seq");
  event.erase("time");
  impl_->durable([&] {
    sql::Stmt(impl_->db, "INSERT INTO events(seq, t_ms, type, body) VALUES (?,?,?,?)")
        .bind(1, seq)
        .bind(2, wall_ms)
        .bind(3, event["type"].get_ref<const std::string&>())
        .bind(4, json_text::dump(event))
        .run();
  });
  event["seq"] = seq;
  event["time"] = iso8601_utc(wall_ms);
  return event;
}

std::vector<json> History::events_after(std::int64_t after_seq, std::size_t limit) {
  sql::Stmt q(impl_->db, "SELECT seq, t_ms, body FROM events WHERE seq > ? ORDER BY seq LIMIT ?");
  q.bind(1, after_seq).bind(2, static_cast<std::int64_t>(limit));
  std::vector<json> out;
  while (q.step()) out.push_back(event_row(q));
  return out;
}

void History::save_state(std::string_view key, const json& value) {
  impl_->durable([&] {
    sql::Stmt(impl_->db,
              "INSERT INTO kv(key, value, updated_ms) VALUES (?,?,strftime('%s','now')*1000) "
              "ON CONFLICT(key) DO UPDATE SET value=excluded.value, updated_ms=excluded.updated_ms")
        .bind(1, key)
        .bind(2, json_text::dump(value))
        .run();
  });
}

std::optional<json> History::load_state(std::string_view key) {
  return history::load_state(impl_->db, key);
}

json History::query(const HistoryQuery& q) {
  impl_->flush();
  return run_query(impl_->db, q);
}

RetentionStats History::apply_retention(std::int64_t now_ms) {
  impl_->flush();
  return history::apply_retention(impl_->db, impl_->cfg, now_ms, {});
}

}  // namespace hydro::history
