#pragma once
// The backup tests' view of a SQLite file: one query's rows as text, read
// from the file as it stands (immutable: no lock, no journal), so two
// databases compare as strings.
#include <sqlite3.h>

#include <string>

namespace hydro::ctltest {

// One query's rows as text, "|" between columns, one row a line.
inline std::string rows(const std::string& db, const std::string& sql) {
  sqlite3* h = nullptr;
  sqlite3_open_v2(("file:" + db + "?immutable=1").c_str(), &h,
                  SQLITE_OPEN_READONLY | SQLITE_OPEN_URI, nullptr);
  std::string out;
  sqlite3_stmt* st = nullptr;
  if (sqlite3_prepare_v2(h, sql.c_str(), -1, &st, nullptr) != SQLITE_OK) out = sqlite3_errmsg(h);
  while (st != nullptr && sqlite3_step(st) == SQLITE_ROW) {
    for (int c = 0; c < sqlite3_column_count(st); ++c) {
      const auto* t = sqlite3_column_text(st, c);
      out += (t ? reinterpret_cast<const char*>(t) : "NULL") + std::string("|");
    }
    out += "\n";
  }
  sqlite3_finalize(st);
  sqlite3_close(h);
  return out;
}

}  // namespace hydro::ctltest
