// HistoryReader: a history file opened without writing anything.
#include <sys/stat.h>

#include <cerrno>
#include <cstring>

#include "hydro/history/read.hpp"
#include "rows.hpp"
#include "sqlite.hpp"

namespace hydro::history {

namespace {

bool exists(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0;
}

}  // namespace

HistoryReader::HistoryReader(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    throw HistoryError("history database " + path + ": " + std::strerror(errno));
  }
  if (!S_ISREG(st.st_mode)) throw HistoryError("history database " + path + ": not a file");
  // hydrod keeps its file in WAL mode, and a WAL file records that in its
  // header. Opened with plain mode=ro, SQLite then creates <file>-wal and
  // <file>-shm beside it, and being read-only cannot remove them again: a
  // copy on a laptop would collect two stray files per look. With no -wal
  // beside it, every commit is in the file itself (hydrod checkpoints and
  // removes the WAL when it stops; a copy of the file alone carries none), so
  // immutable=1 reads it with no locks and no side files. With a -wal beside
  // it (the live file under a running hydrod, or a copy taken together with
  // its WAL), immutable would silently skip the commits in the WAL and could
  // read a half-checkpointed file, so mode=ro reads it as any reader would
  // (WAL readers need the -shm index; SQLite creates it if missing).
  immutable_ = !exists(path + "-wal");
  db_ = std::make_unique<sql::Db>(path, immutable_ ? sql::Db::Mode::immutable
                                                   : sql::Db::Mode::read_only);
  // The first statement that reads the file: a file that is not a database
  // fails here, by name; one without our schema table is some other database.
  std::int64_t version = 0;
  try {
    sql::Stmt q(*db_, "SELECT COALESCE(MAX(version), 0) FROM schema_version");
    if (q.step()) version = q.int64(0);
  } catch (const HistoryError& e) {
    const bool other_db =
        std::strstr(e.what(), "no such table: schema_version") != nullptr;
    if (!other_db) throw;
    throw HistoryError("history database " + path +
                       ": not a hydrod history (no schema_version table)");
  }
  if (version < 1 || version > kSchemaVersion) {
    throw HistoryError("history database " + path + ": schema version " +
                       std::to_string(version) + " is not one this hydroctl reads (1.." +
                       std::to_string(kSchemaVersion) + ")");
  }
}

HistoryReader::~HistoryReader() = default;

nlohmann::json HistoryReader::query(const HistoryQuery& q) { return run_query(*db_, q); }

std::optional<nlohmann::json> HistoryReader::load_state(std::string_view key) {
  return history::load_state(*db_, key);
}

}  // namespace hydro::history
