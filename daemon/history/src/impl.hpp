#pragma once
// The writer's state (history.cpp); the read side's internals are in rows.hpp.
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "hydro/history/history.hpp"
#include "rows.hpp"
#include "sqlite.hpp"

namespace hydro::history {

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

  HistoryConfig cfg;
  sql::Db db;
  std::vector<Reading> buffer;
};

}  // namespace hydro::history
