#pragma once
// A private temp directory with a real SQLite history file for each test.
#include <sqlite3.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "hydro/history/history.hpp"

namespace hydro::history::test {

class TempDir {
 public:
  TempDir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "hydro-history-XXXXXX").string();
    if (mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  [[nodiscard]] const std::string& path() const { return path_; }
  [[nodiscard]] std::string file(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

// Counts rows through a second, independent connection: what another
// process (or a crash survivor) would see on disk.
inline std::int64_t count_rows(const std::string& db_file, const std::string& where_sql) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open_v2(db_file.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  const std::string sql = "SELECT COUNT(*) FROM " + where_sql;
  EXPECT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &st, nullptr), SQLITE_OK) << sqlite3_errmsg(db);
  std::int64_t n = -1;
  if (sqlite3_step(st) == SQLITE_ROW) n = sqlite3_column_int64(st, 0);
  sqlite3_finalize(st);
  sqlite3_close(db);
  return n;
}

inline void exec_sql(const std::string& db_file, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(db_file.c_str(), &db), SQLITE_OK);
  char* err = nullptr;
  ASSERT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err), SQLITE_OK) << err;
  sqlite3_close(db);
}

constexpr std::int64_t kT0 = 1'714'557'600'000;  // 2024-05-01T10:00:00Z
constexpr std::int64_t kDayMs = 86'400'000;

inline Reading reading(std::int64_t t_ms, double ph, double tds_ppm, double volume_l) {
  Reading r;
  r.wall_ms = t_ms;
  r.ph = ph;
  r.tds_ppm = tds_ppm;
  r.volume_l = volume_l;
  r.temperature_c = 25.0;
  r.ph_adc = 600;
  r.tds_adc = 90;
  r.temp_adc = 500;
  r.echo_us = 1200;
  return r;
}

inline DoseRecord dose(std::int64_t id, const std::string& pump, int pulse_ms, std::int64_t t_ms) {
  DoseRecord d;
  d.id = id;
  d.pump = pump;
  d.pulse_ms = pulse_ms;
  d.volume_ml = pulse_ms / 500.0;
  d.reason = "fis: test";
  d.created_ms = t_ms;
  return d;
}

}  // namespace hydro::history::test
