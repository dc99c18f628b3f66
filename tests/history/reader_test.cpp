// HistoryReader: a history file read without a daemon and without writing,
// on real SQLite files written by the real writer.
#include <filesystem>
#include <fstream>
#include <set>

#include "hydro/history/read.hpp"
#include "temp_db.hpp"

namespace hydro::history::test {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

HistoryConfig in_dir() {
  HistoryConfig c;
  c.db_file = "history.sqlite";
  return c;
}

void write_session(History& h) {
  for (int i = 0; i < 50; ++i) {
    Reading r;
    r.wall_ms = kT0 + i * 10'000;
    r.ph = 5.0 + i * 0.01;
    r.tds_ppm = 900;
    h.add_reading(r);
  }
  h.flush();
  DoseRecord d;
  d.id = 1;
  d.pump = "ph_up";
  d.pulse_ms = 1477;
  d.volume_ml = 3;
  d.reason = "fis";
  d.created_ms = kT0 + 60'000;
  h.dose_pending(d);
  h.dose_done(1, kT0 + 62'000);
  h.save_state("core", {{"band", {{"ph_min", 5.8}}}});
}

HistoryQuery everything() {
  return parse_history_query({{"since_s", kT0 / 1000}, {"until_s", kT0 / 1000 + 3600}}, 0);
}

std::set<std::string> files_in(const std::string& dir) {
  std::set<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) out.insert(e.path().filename().string());
  return out;
}

TEST(HistoryReaderTest, ACopyIsReadImmutableAndGetsNoSideFiles) {
  TempDir live, copy;
  json expected;
  {
    History h(in_dir(), live.path());
    write_session(h);
    expected = h.query(everything());
  }  // hydrod stopped: the WAL is checkpointed into the file and removed
  const std::string file = copy.file("history.sqlite");
  fs::copy_file(live.file("history.sqlite"), file);
  const auto before = fs::last_write_time(file);
  HistoryReader reader(file);
  EXPECT_TRUE(reader.immutable());
  EXPECT_EQ(reader.query(everything()), expected);
  EXPECT_EQ(reader.load_state("core").value()["band"]["ph_min"], 5.8);
  EXPECT_FALSE(reader.load_state("nothing"));
  EXPECT_EQ(files_in(copy.path()), std::set<std::string>{"history.sqlite"});
  EXPECT_EQ(fs::last_write_time(file), before);
}

TEST(HistoryReaderTest, TheLiveFileIsReadWithItsWal) {
  TempDir live;
  History h(in_dir(), live.path());
  write_session(h);
  // The daemon is running: its commits are in history.sqlite-wal, which
  // immutable=1 would not read.
  ASSERT_TRUE(fs::exists(live.file("history.sqlite-wal")));
  HistoryReader reader(live.file("history.sqlite"));
  EXPECT_FALSE(reader.immutable());
  EXPECT_EQ(reader.query(everything()), h.query(everything()));
  EXPECT_EQ(reader.query(everything())["readings"].size(), 50u);
  // Rows the daemon writes later are seen too: reading never blocks it.
  Reading r;
  r.wall_ms = kT0 + 600'000;
  h.add_reading(r);
  h.flush();
  EXPECT_EQ(reader.query(everything())["readings"].size(), 51u);
}

TEST(HistoryReaderTest, NothingElseIsTakenForAHistory) {
  TempDir dir;
  const auto error_of = [](const std::string& path) -> std::string {
    try {
      HistoryReader r(path);
    } catch (const HistoryError& e) {
      return e.what();
    }
    return "(opened)";
  };
  EXPECT_NE(error_of(dir.file("missing.sqlite")).find("missing.sqlite: No such file or directory"),
            std::string::npos);
  EXPECT_NE(error_of(dir.path()).find(": not a file"), std::string::npos);
  std::ofstream(dir.file("notes.txt")) << "pH 5.9 on Monday, topped up 2 L\n";
  EXPECT_NE(error_of(dir.file("notes.txt")).find("notes.txt"), std::string::npos);
  EXPECT_NE(error_of(dir.file("notes.txt")).find("not a database"), std::string::npos)
      << error_of(dir.file("notes.txt"));
  exec_sql(dir.file("other.sqlite"), "CREATE TABLE recipes (name TEXT)");
  EXPECT_NE(error_of(dir.file("other.sqlite")).find("not a hydrod history"), std::string::npos)
      << error_of(dir.file("other.sqlite"));
  {
    History h(in_dir(), dir.path());
  }
  exec_sql(dir.file("history.sqlite"), "UPDATE schema_version SET version = 99");
  EXPECT_NE(error_of(dir.file("history.sqlite")).find("schema version 99"), std::string::npos)
      << error_of(dir.file("history.sqlite"));
  // None of the failed opens left a file behind.
  EXPECT_EQ(files_in(dir.path()),
            (std::set<std::string>{"history.sqlite", "notes.txt", "other.sqlite"}));
}

}  // namespace
}  // namespace hydro::history::test
