// `hydroctl backup` from a real hydrod on mega-sim (the real firmware) while
// it doses, then `hydroctl restore --state-dir` into a fresh directory: the
// restored database is the live one as of one commit (every row up to the
// snapshot's newest is the live row, byte for byte; a dose still in flight
// then differs only in the columns it settles later), the calibration is the
// same, and a hydrod started on it shows the same band, calibration and
// learned response. Restore is refused while hydrod has the target open.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <atomic>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "e2e_rig.hpp"
#include "sqlite_rows.hpp"
#include "hydroctl_process.hpp"

namespace {

using hydro::apptest::HydrodProcess;
using hydro::apptest::calibration_point;
using hydro::apptest::Rig;
using hydro::apptest::start_sim;
using hydro::ctltest::Ran;
using hydro::ctltest::rows;
using nlohmann::json;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

Ran hydroctl(const std::string& args) { return hydro::ctltest::hydroctl(args, "TZ=UTC"); }

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  for (std::size_t at = 0, nl; (nl = text.find('\n', at)) != std::string::npos; at = nl + 1)
    out.push_back(text.substr(at, nl - at));
  return out;
}
long long newest(const std::string& db, const std::string& table, const std::string& key) {
  const auto r = rows(db, "SELECT COALESCE(MAX(" + key + "), 0) FROM " + table);
  return std::stoll(r);
}

TEST(BackupEndToEnd, ABackupTakenWhileDosingRestoresTheSameRowsCalibrationAndResponse) {
  Rig rig(start_sim({"--ph", "7.0", "--tds-ppm", "1200"}));
  {
    // Three and a half days of readings first, so that the copy takes long
    // enough for doses to be recorded while it runs.
    auto& schema = rig.start_hydrod();
    const std::string db = schema.db_path();
    rig.stop_hydrod();
    sqlite3* h = nullptr;
    ASSERT_EQ(sqlite3_open(db.c_str(), &h), SQLITE_OK);
    const auto now_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                            std::chrono::system_clock::now().time_since_epoch())
                            .count();
    ASSERT_EQ(
        sqlite3_exec(
            h,
            ("WITH RECURSIVE n(i) AS (SELECT 1 UNION ALL SELECT i + 1 FROM n WHERE i < 150000) "
             "INSERT INTO readings (t_ms, ph, tds_ppm, temperature_c, volume_l, ph_adc, tds_adc) "
             "SELECT " +
             std::to_string(now_ms) + " - (150001 - i) * 2000, 6.0, 1200, 25, 20, 600, 400 FROM n")
                .c_str(),
            nullptr, nullptr, nullptr),
        SQLITE_OK);
    sqlite3_close(h);
  }
  auto& d = rig.start_hydrod();
  ASSERT_EQ(d.request({{"cmd", "pause"}})["ok"], true);  // still while calibrating
  ASSERT_TRUE(d.wait_for([](const json& s) { return s["link"]["up"] == true; }, 30s));
  calibration_point(d, 7.0);
  rig.sim().control({{"cmd", "set"}, {"ph", 4.0}});
  ASSERT_TRUE(d.wait_for([](const json& s) { return s["ph"].is_number() && s["ph"] < 4.5; }, 20s));
  std::this_thread::sleep_for(4s);
  calibration_point(d, 4.0);
  ASSERT_EQ(d.request({{"cmd", "calibrate"}, {"sensor", "ph"}, {"action", "save"}})["ok"], true);
  // Acid now: pH Up doses, and adaptive dosing learns from the first.
  ASSERT_EQ(d.request({{"cmd", "resume"}})["ok"], true);
  json last;
  ASSERT_TRUE(d.wait_for(
      [](const json& s) { return s["adaptive"]["response"]["ph_up"]["doses"].get<int>() > 0; }, 90s,
      &last))
      << last.dump(2);

  const std::string dir = fs::path(d.config_path()).parent_path().string();
  const std::string archive = dir + "/backup.tar";
  const std::string socket = "--socket " + d.socket_path() + " ";
  // Paused (nothing learned after this: the live state stays comparable),
  // manual AB-mix doses all through the backup: they go the automatic doses'
  // way (recorded durably, then PULSE) and the backup must not hold them up.
  ASSERT_EQ(d.request({{"cmd", "pause"}})["ok"], true);
  ASSERT_TRUE(d.wait_for([](const json& s) { return s["pumps"]["ph_up"]["on"] == false; }, 10s));
  // Without a file passed along there is nothing to write into.
  const json no_file = d.request({{"cmd", "backup"}});
  EXPECT_EQ(no_file["ok"], false);
  EXPECT_NE(no_file["error"]["message"].get<std::string>().find("hydroctl backup FILE"),
            std::string::npos)
      << no_file;
  std::atomic<bool> done{false};
  Ran backup;
  std::thread taker([&] {
    backup = hydroctl(socket + "backup " + archive + " --json");
    done = true;
  });
  while (!done) {
    d.request({{"cmd", "dose"}, {"pump", "ab_mix"}, {"ms", 60}});
    std::this_thread::sleep_for(20ms);
  }
  taker.join();
  const json after = d.status();
  ASSERT_EQ(backup.code, 0) << backup.out;
  const json reply = json::parse(backup.out);
  EXPECT_EQ(reply["members"][0]["name"], "state/history.sqlite");
  const json calibration = d.request({{"cmd", "calibrate"}, {"sensor", "ph"}, {"action", "show"}});

  // hydrod has the target open: refused, named.
  const Ran busy = hydroctl("restore " + archive + " --state-dir " + dir + "/state");
  EXPECT_EQ(busy.code, 1) << busy.out;
  EXPECT_NE(busy.out.find("is open in process " + std::to_string(d.pid())), std::string::npos)
      << busy.out;
  rig.stop_hydrod();

  const std::string fresh = hydro::apptest::make_temp_dir("hydro-restored");
  const Ran restored = hydroctl("restore " + archive + " --state-dir " + fresh + "/state");
  ASSERT_EQ(restored.code, 0) << restored.out;
  const std::string live = dir + "/state/history.sqlite", copy = fresh + "/state/history.sqlite";
  // Doses were recorded while hydrod wrote the archive.
  const auto t0 = reply["created_ms"].get<long long>();
  const auto t1 = t0 + reply["duration_ms"].get<long long>();
  EXPECT_GE(std::stoll(rows(live, "SELECT COUNT(*) FROM doses WHERE created_ms BETWEEN " +
                                      std::to_string(t0) + " AND " + std::to_string(t1))),
            1)
      << "no dose recorded in the " << t1 - t0 << " ms the backup took";
  // Append-only tables: the snapshot is the live table up to its newest row.
  for (const auto& [table, key] :
       {std::pair{"readings", "id"}, {"events", "seq"}, {"cycles", "id"}}) {
    const auto n = newest(copy, table, key);
    EXPECT_GT(n, 0) << table;
    const std::string upto = std::string("SELECT * FROM ") + table + " WHERE " + key +
                             " <= " + std::to_string(n) + " ORDER BY " + key;
    EXPECT_EQ(rows(copy, upto), rows(live, upto)) << table;
  }
  // Doses and alarms: the same rows; what a row settles later (a dose's
  // state, an alarm's clearing) may have moved on, the rest is equal.
  const auto n_doses = newest(copy, "doses", "id");
  EXPECT_GT(n_doses, 0);
  const std::string fixed =
      "SELECT id, pump, pulse_ms, volume_ml, reason, created_ms FROM doses WHERE id <= " +
      std::to_string(n_doses) + " ORDER BY id";
  EXPECT_EQ(rows(copy, fixed), rows(live, fixed));
  // A dose the snapshot has settled is the live row, every column.
  std::string settled_ids = "0";
  for (const auto& line :
       lines(rows(copy, "SELECT id FROM doses WHERE state IN ('done', 'rejected')")))
    settled_ids += "," + line.substr(0, line.find('|'));
  const std::string settled = "SELECT * FROM doses WHERE id IN (" + settled_ids + ") ORDER BY id";
  EXPECT_NE(settled_ids, "0");
  EXPECT_EQ(rows(copy, settled), rows(live, settled));
  const std::string alarms = "SELECT id, code, message, raised_ms FROM alarms WHERE id <= " +
                             std::to_string(newest(copy, "alarms", "id")) + " ORDER BY id";
  EXPECT_EQ(rows(copy, alarms), rows(live, alarms));
  // The learned response as saved: the live one (nothing learned since).
  const auto core_response = [](const std::string& db) {
    const auto v = rows(db, "SELECT value FROM kv WHERE key = 'core'");
    return json::parse(v.substr(0, v.rfind('|')))["response"];
  };
  EXPECT_EQ(core_response(copy), core_response(live));
  EXPECT_FALSE(core_response(copy).empty());
  // Saved once, before the backup: the calibration row is the live one.
  const std::string cal = "SELECT * FROM kv WHERE key = 'calibration'";
  EXPECT_NE(rows(copy, cal), "");
  EXPECT_EQ(rows(copy, cal), rows(live, cal));

  // A hydrod on the restored state (no Mega plugged in: nothing moves) shows
  // what the live one showed around the backup.
  HydrodProcess restored_d(fresh, json::object());
  const json st = restored_d.status();
  EXPECT_EQ(st["band"], after["band"]);
  EXPECT_EQ(st["paused"], after["paused"]);
  // What was learned (the response's `at` is today's reading, not learned).
  for (const char* pump : {"ph_up", "ph_down", "ab_mix"})
    EXPECT_EQ(st["adaptive"]["response"][pump]["doses"],
              after["adaptive"]["response"][pump]["doses"])
        << pump;
  EXPECT_GT(st["adaptive"]["response"]["ph_up"]["doses"].get<int>(), 0);
  const json restored_cal =
      restored_d.request({{"cmd", "calibrate"}, {"sensor", "ph"}, {"action", "show"}});
  EXPECT_EQ(restored_cal["result"]["active"], calibration["result"]["active"])
      << restored_cal.dump(2);
  EXPECT_EQ(calibration["result"]["active"]["source"], "saved") << calibration.dump(2);
  EXPECT_EQ(restored_d.stop(), 0);
  fs::remove_all(fresh);
}

}  // namespace
