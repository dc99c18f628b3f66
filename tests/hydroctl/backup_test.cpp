// `hydroctl restore` against real archives of real SQLite files (written by
// hydro::backup::write_backup, as hydrod writes them): a good one restores
// the same rows into a fresh directory and GNU tar lists it; a flipped bit in
// any member, a truncation, a corrupt database behind a correct checksum, a
// foreign tar and a file that is no tar at all are each refused with the bad
// member named, and the target directory is left as it was, byte for byte.
// (GNU tar runs as a process: that test is labelled needs_threads.)
// The archive taken from a running hydrod is tests/hydroctl/backup_e2e_test.cpp's.
#include <fcntl.h>
#include <sqlite3.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <gtest/gtest.h>

#include "hydro/history/backup.hpp"
#include "sqlite_rows.hpp"
#include "hydro/history/history.hpp"
#include "test_server.hpp"

namespace hydro::cli::test {
namespace {

namespace fs = std::filesystem;

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}
void spit(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

// Every file below `dir` with its bytes' hash: the directory "as it was".
std::map<std::string, std::string> tree(const std::string& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    out[fs::relative(e.path(), dir).string()] =
        e.is_regular_file() ? backup::sha256_file(e.path().string()) : "dir";
  return out;
}

// The rows of a table, in key order, as text.
std::string table_rows(const std::string& db, const std::string& table) {
  return hydro::ctltest::rows(db, "SELECT * FROM " + table + " ORDER BY 1");
}

// The data offset of member `name` in a ustar archive.
std::size_t data_of(const std::string& tar, const std::string& name) {
  for (std::size_t at = 0; at + 512 <= tar.size(); at += 512)
    if (tar.compare(at, name.size() + 1, name + std::string(1, '\0')) == 0 &&
        tar.compare(at + 257, 5, "ustar") == 0)
      return at + 512;
  ADD_FAILURE() << "no member " << name;
  return 0;
}

class RestoreArchive : public ::testing::Test {
 protected:
  void SetUp() override {
    state_ = tmp_.file("state");
    fs::create_directories(state_);
    {
      history::History h(history::HistoryConfig{}, state_);  // the real schema
    }
    sqlite3* db = nullptr;
    sqlite3_open((state_ + "/history.sqlite").c_str(), &db);
    sqlite3_exec(
        db,
        "INSERT INTO readings (t_ms, ph, tds_ppm) VALUES (1000, 6.1, 900), (2000, 6.2, 910);"
        "INSERT INTO kv (key, value, updated_ms) VALUES ('calibration', "
        "'{\"ph\":{\"slope\":57.1}}', 5);",
        nullptr, nullptr, nullptr);
    sqlite3_close(db);
    spit(tmp_.file("hydrod.json"), "{\"serial\": {\"port\": \"/dev/ttyACM0\"}}\n");
    archive_ = tmp_.file("good.tar");
    const int fd = ::open(archive_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0640);
    backup::write_backup(
        fd, {state_, state_ + "/history.sqlite", tmp_.file("hydrod.json"), "rack1", "0.1.0"},
        tmp_.file("scratch"), kNow);
    ::close(fd);
    good_ = slurp(archive_);
    // The target: a restored state dir the refused archives must not touch.
    target_ = tmp_.file("target");
    ASSERT_EQ(run_cli({"restore", archive_, "--state-dir", target_}, "/nonexistent").code, 0);
  }

  CliResult restore(const std::string& bytes) {
    spit(tmp_.file("bad.tar"), bytes);
    return run_cli({"restore", tmp_.file("bad.tar"), "--state-dir", target_}, "/nonexistent");
  }

  TempDir tmp_;
  std::string state_, archive_, good_, target_;
};

TEST_F(RestoreArchive, AGoodArchiveRestoresTheSameRowsAndKeepsWhatItReplaced) {
  for (const char* table : {"readings", "kv", "schema_version"})
    EXPECT_EQ(table_rows(target_ + "/history.sqlite", table), table_rows(state_ + "/history.sqlite", table))
        << table;
  EXPECT_NE(table_rows(target_ + "/history.sqlite", "kv").find("57.1"), std::string::npos);
  const auto r = run_cli({"restore", archive_, "--state-dir", target_, "--config",
                          tmp_.file("restored.json"), "--json"},
                         "/nonexistent");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto out = json::parse(r.out);
  EXPECT_EQ(out["instance"], "rack1");
  // The first restore's files were set aside, not lost.
  ASSERT_TRUE(out["replaced"].is_string()) << r.out;
  EXPECT_TRUE(fs::exists(out["replaced"].get<std::string>() + "/history.sqlite"));
  EXPECT_EQ(slurp(tmp_.file("restored.json")), slurp(tmp_.file("hydrod.json")));
}

TEST_F(RestoreArchive, EveryDamageIsRefusedNamingTheMemberAndNothingChanges) {
  const auto before = tree(target_);
  const auto flipped = [&](std::size_t at) {
    auto b = good_;
    b[at] = static_cast<char>(b[at] ^ 0x10);
    return b;
  };
  const std::size_t db = data_of(good_, "state/history.sqlite");
  const std::size_t manifest = data_of(good_, "manifest.json");
  struct Case {
    const char* what;
    std::string bytes;
    const char* names;
  };
  const Case cases[] = {
      {"a bit in the database", flipped(db + 5000), "member state/history.sqlite is damaged"},
      {"a bit in the config", flipped(data_of(good_, "config/hydrod.json") + 3),
       "member config/hydrod.json is damaged"},
      {"a bit in the manifest", flipped(manifest + 40), "member manifest.json is damaged"},
      {"a bit in a header", flipped(db - 512 + 130), "fails its checksum"},
      {"cut inside the database", good_.substr(0, db + 4096),
       "member state/history.sqlite is truncated"},
      {"cut before the end marker", good_.substr(0, good_.size() - 1024),
       "truncated after member manifest.json.sha256"},
      {"no tar at all", "hello\n", "not a hydroctl backup (not a tar archive"},
  };
  for (const auto& c : cases) {
    const auto r = restore(c.bytes);
    EXPECT_EQ(r.code, 1) << c.what;
    EXPECT_NE(r.err.find(c.names), std::string::npos) << c.what << ": " << r.err;
    EXPECT_NE(r.err.find("refused, nothing was changed"), std::string::npos)
        << c.what << ": " << r.err;
    EXPECT_EQ(tree(target_), before) << c.what;
  }
}

// GNU tar lists our archive, and refuses nothing of it; an archive GNU tar
// made (no manifest) is foreign to restore.
TEST_F(RestoreArchive, TarListsOursAndATarOfItsOwnIsForeign) {
  FILE* p = ::popen(("tar tf " + archive_).c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string listing;
  char buf[512];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) listing.append(buf, n);
  ASSERT_EQ(::pclose(p), 0) << "is GNU tar installed?";
  EXPECT_EQ(listing,
            "state/history.sqlite\nconfig/hydrod.json\nmanifest.json\nmanifest.json.sha256\n");
  const auto before = tree(target_);
  ASSERT_EQ(
      std::system(
          ("tar cf " + tmp_.file("foreign.tar") + " -C " + tmp_.path() + " hydrod.json").c_str()),
      0);
  const auto r = restore(slurp(tmp_.file("foreign.tar")));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("not a hydroctl backup (no manifest.json in the archive)"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(tree(target_), before);
}

// Right checksums over a wrong database (it was corrupt when backed up):
// SQLite's own check names it.
TEST_F(RestoreArchive, ACorruptDatabaseBehindGoodChecksumsFailsIntegrityCheck) {
  const auto before = tree(target_);
  auto bytes = slurp(state_ + "/history.sqlite");
  // Page 2 onwards are b-tree pages (schema_version, readings, ...): garble
  // one's cell pointers, not the file header.
  for (std::size_t i = 4096 + 8; i < 4096 + 24; ++i) bytes[i] = static_cast<char>(0xff);
  spit(state_ + "/history.sqlite", bytes);
  const int fd = ::open(tmp_.file("corrupt.tar").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0640);
  try {
    backup::write_backup(fd, {state_, state_ + "/history.sqlite", "", "", "0.1.0"},
                         tmp_.file("scratch"), kNow);
  } catch (const backup::BackupError& e) {
    GTEST_SKIP() << "SQLite refused to copy the garbled file: " << e.what();
  }
  ::close(fd);
  const auto r =
      run_cli({"restore", tmp_.file("corrupt.tar"), "--state-dir", target_}, "/nonexistent");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("member state/history.sqlite fails PRAGMA integrity_check"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(tree(target_), before);
}

}  // namespace
}  // namespace hydro::cli::test
