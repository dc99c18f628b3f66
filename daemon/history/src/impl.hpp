#pragma once
// Internals shared by history.cpp and query.cpp.
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "hydro/history/history.hpp"
#include "sqlite.hpp"

namespace hydro::history {

std::optional<DoseState> dose_state_from_string(std::string_view s);

inline constexpr const char* kDoseSelect =
    "SELECT id, pump, pulse_ms, volume_ml, reason, state, created_ms, sent_ms, finished_ms, "
    "error FROM doses";
DoseRecord read_dose(const sql::Stmt& q);  // a row of kDoseSelect
nlohmann::json event_row(const sql::Stmt& q);  // columns seq, t_ms, body
// The `history` request on any connection (the daemon's, or a reader's).
nlohmann::json run_query(sql::Db& db, const HistoryQuery& q);

struct Impl {
  Impl(HistoryConfig c, const std::string& state_dir);

  // Doses, alarms, cycle and fill records, events and the core's state are
  // written at once, each in its own transaction with synchronous=FULL (the
  // WAL is fsynced before the commit returns): a dose recorded pending must
  // still be there after a power cut, or a restart could double a day's dose;
  // an event seq must never be handed out twice. They are a few rows per
  // minute, so the extra fsyncs cost the SD card nothing next to readings,
  // which are the bulk and are batched under synchronous=NORMAL.
  template <class F>
  void durable(F&& write) {
    db.exec("PRAGMA synchronous=FULL");
    struct Restore {
      sql::Db& db;
      ~Restore() {
        try {
          db.exec("PRAGMA synchronous=NORMAL");
        } catch (const HistoryError&) {
          // Keeping FULL is safe, only slower.
        }
      }
    } restore{db};
    sql::Transaction tx(db);
    write();
    tx.commit();
  }

  void migrate();
  void flush();
  void dose_transition(std::int64_t id, DoseState to, std::int64_t wall_ms,
                       std::string_view error);
  void alarm_update(std::int64_t id, const char* what, const char* sql_text, std::int64_t wall_ms,
                    std::string_view text);
  nlohmann::json query(const HistoryQuery& q);

  HistoryConfig cfg;
  sql::Db db;
  std::vector<Reading> buffer;
};

}  // namespace hydro::history
