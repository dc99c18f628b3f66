// The history store against a real SQLite file in a temp directory.
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>

#include "hydro/history/time.hpp"
#include "temp_db.hpp"

namespace hydro::history::test {
namespace {

using nlohmann::json;

HistoryConfig small_batches(int batch_rows) {
  HistoryConfig c;
  c.batch_rows = batch_rows;
  return c;
}

TEST(HistoryConfigTest, SectionParsesAndValidates) {
  struct Case {
    const char* json;
    const char* error;  // substring of the first error, or "" for none
  };
  const Case cases[] = {
      {"null", ""},
      {R"({"flush_interval_s": 10, "batch_rows": 50, "retention_days": 30})", ""},
      {R"({"batch_rows": 0})", "history.batch_rows"},
      {R"({"flush_interval_s": 0.1})", "history.flush_interval_s"},
      {R"({"retention_days": 5, "thin_after_days": 7})", "must not exceed retention_days"},
      {R"({"retension_days": 30})", "history.retension_days"},
      {R"({"db_file": 3})", "history.db_file"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.json);
    const json j = json::parse(c.json);
    config::Issues issues;
    const auto cfg =
        parse_history_config(config::ObjectReader(j.is_null() ? nullptr : &j, "history", issues),
                             issues);
    if (*c.error == '\0') {
      EXPECT_TRUE(issues.ok()) << issues.str();
    } else {
      ASSERT_FALSE(issues.ok());
      EXPECT_NE(issues.str().find(c.error), std::string::npos) << issues.str();
    }
    if (j.is_null()) {
      EXPECT_EQ(cfg.batch_rows, HistoryConfig{}.batch_rows);
      EXPECT_EQ(cfg.retention_days, HistoryConfig{}.retention_days);
    }
  }
}

TEST(HistoryConfigTest, DbFileDefaultsToStateDir) {
  HistoryConfig c;
  EXPECT_EQ(history_db_path(c, "/var/lib/hydroctl"), "/var/lib/hydroctl/history.sqlite");
  EXPECT_EQ(history_db_path(c, "/var/lib/hydroctl/"), "/var/lib/hydroctl/history.sqlite");
  c.db_file = "h.db";
  EXPECT_EQ(history_db_path(c, "/s"), "/s/h.db");
  c.db_file = "/data/h.db";
  EXPECT_EQ(history_db_path(c, "/s"), "/data/h.db");
}

TEST(HistoryTimeTest, Iso8601RoundTrips) {
  EXPECT_EQ(iso8601_utc(kT0 + 250), "2024-05-01T10:00:00.250Z");
  EXPECT_EQ(iso8601_utc(0), "1970-01-01T00:00:00.000Z");
  EXPECT_EQ(parse_iso8601_utc("2024-05-01T10:00:00.250Z"), kT0 + 250);
  EXPECT_EQ(parse_iso8601_utc("2024-05-01T10:00:00Z"), kT0);
  EXPECT_EQ(parse_iso8601_utc("2024-02-30T10:00:00Z"), std::nullopt);
  EXPECT_EQ(parse_iso8601_utc("2024-05-01 10:00:00"), std::nullopt);
  EXPECT_EQ(parse_iso8601_utc(""), std::nullopt);
}

TEST(HistoryTest, CreatesWalDatabaseWithSchemaVersion) {
  TempDir dir;
  History h({}, dir.path());
  EXPECT_EQ(h.path(), dir.file("history.sqlite"));
  EXPECT_EQ(count_rows(h.path(), "schema_version WHERE version = 1"), 1);
  EXPECT_TRUE(std::filesystem::exists(dir.file("history.sqlite-wal")));
}

TEST(HistoryTest, ReadingsAreBufferedUntilFlushAndSurviveReopen) {
  TempDir dir;
  const std::string file = dir.file("history.sqlite");
  {
    History h(small_batches(3), dir.path());
    h.add_reading(reading(kT0, 5.0, 300, 20));
    h.add_reading(reading(kT0 + 1000, 5.1, 301, 20));
    EXPECT_EQ(h.buffered_readings(), 2u);
    EXPECT_EQ(count_rows(file, "readings"), 0) << "written before the batch was full";
    h.flush();
    EXPECT_EQ(h.buffered_readings(), 0u);
    EXPECT_EQ(count_rows(file, "readings"), 2);

    for (int i = 0; i < 3; ++i) h.add_reading(reading(kT0 + 2000 + i * 1000, 5.2, 302, 20));
    EXPECT_EQ(count_rows(file, "readings"), 5) << "a full batch is written at once";
    h.add_reading(reading(kT0 + 9000, 5.3, 303, 20));
    EXPECT_EQ(count_rows(file, "readings"), 5);
  }  // the destructor flushes the last one
  EXPECT_EQ(count_rows(file, "readings"), 6);
  History reopened(small_batches(3), dir.path());
  HistoryQuery q;
  q.since_ms = kT0;
  q.until_ms = kT0 + 10'000;
  q.kinds = {"readings"};
  EXPECT_EQ(reopened.query(q)["readings"].size(), 6u);
}

TEST(HistoryTest, ReadingRoundTripKeepsNullsRawValuesAndFaults) {
  TempDir dir;
  History h({}, dir.path());
  Reading r = reading(kT0, 4.5, 300, 19.5);
  r.tds_ppm.reset();
  r.tds_adc.reset();
  r.faults = {"tds_probe_stuck", "sonar_no_echo"};
  h.add_reading(r);
  HistoryQuery q;
  q.since_ms = kT0;
  q.until_ms = kT0;
  q.kinds = {"readings"};
  const json row = h.query(q)["readings"].at(0);
  EXPECT_EQ(row["time"], "2024-05-01T10:00:00.000Z");
  EXPECT_DOUBLE_EQ(row["ph"].get<double>(), 4.5);
  EXPECT_TRUE(row["tds_ppm"].is_null());
  EXPECT_DOUBLE_EQ(row["volume_l"].get<double>(), 19.5);
  EXPECT_EQ(row["raw"]["ph_adc"], 600);
  EXPECT_TRUE(row["raw"]["tds_adc"].is_null());
  EXPECT_EQ(row["faults"], json({"sonar_no_echo", "tds_probe_stuck"}));
}

TEST(HistoryTest, DoseLifecycleTransitions) {
  struct Case {
    const char* name;
    std::vector<DoseState> steps;
    DoseState final_state;
    const char* error;  // expected HistoryError on the last step, "" for none
  };
  const Case cases[] = {
      {"done", {DoseState::sent, DoseState::done}, DoseState::done, ""},
      {"rejected before accept", {DoseState::rejected}, DoseState::rejected, ""},
      {"rejected after accept", {DoseState::sent, DoseState::rejected}, DoseState::rejected, ""},
      {"interrupted", {DoseState::sent, DoseState::interrupted}, DoseState::interrupted, ""},
      {"sent twice", {DoseState::sent, DoseState::sent}, DoseState::sent, "already sent"},
      {"done twice", {DoseState::done, DoseState::done}, DoseState::done, "already done"},
  };
  TempDir dir;
  History h({}, dir.path());
  std::int64_t id = 0;
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    ++id;
    h.dose_pending(dose(id, "ph_up", 500, kT0));
    for (std::size_t i = 0; i < c.steps.size(); ++i) {
      const auto step = [&] {
        const std::int64_t t = kT0 + 100 * static_cast<std::int64_t>(i + 1);
        switch (c.steps[i]) {
          case DoseState::sent: h.dose_sent(id, t); break;
          case DoseState::done: h.dose_done(id, t); break;
          case DoseState::rejected: h.dose_rejected(id, t, "NAK interlock"); break;
          case DoseState::interrupted: h.dose_interrupted(id, t, "link down"); break;
          case DoseState::pending: break;
        }
      };
      if (i + 1 == c.steps.size() && *c.error != '\0') {
        try {
          step();
          ADD_FAILURE() << "no error";
        } catch (const HistoryError& e) {
          EXPECT_NE(std::string(e.what()).find(c.error), std::string::npos) << e.what();
        }
      } else {
        step();
      }
    }
    const auto d = h.dose(id);
    ASSERT_TRUE(d.has_value());
    EXPECT_EQ(d->state, c.final_state);
  }
  EXPECT_THROW(h.dose_done(999, kT0), HistoryError);
  EXPECT_THROW(h.dose_pending(dose(1, "ph_up", 500, kT0)), HistoryError) << "duplicate id";
  EXPECT_EQ(h.max_dose_id(), id);
  const auto rejected = h.dose(2);
  EXPECT_EQ(rejected->error, "NAK interlock");
  EXPECT_EQ(rejected->finished_ms, kT0 + 100);
}

// A real crash: a child process records doses and a fill, then dies without
// running any destructor. The parent reopens the file like hydrod at boot.
TEST(HistoryTest, CrashMidDoseIsRecoveredAsInterrupted) {
  TempDir dir;
  {
    History h({}, dir.path());
    h.dose_pending(dose(1, "ph_up", 400, kT0 - 60'000));
    h.dose_sent(1, kT0 - 59'990);
    h.dose_done(1, kT0 - 59'590);
  }
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    History h({}, dir.path());
    h.dose_pending(dose(2, "ph_up", 1200, kT0));
    h.dose_sent(2, kT0 + 10);
    h.dose_pending(dose(3, "ab_mix", 5000, kT0 + 20));
    h.fill_started(kT0 + 30, 18.5, "18.5 L < 19.0 L");
    h.add_reading(reading(kT0 + 40, 5.0, 300, 18.5));
    std::_Exit(0);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));

  History h({}, dir.path());
  const auto recovered = h.recover_interrupted(kT0 + 120'000);
  ASSERT_EQ(recovered.size(), 2u);
  EXPECT_EQ(recovered[0].id, 2);
  EXPECT_EQ(recovered[0].pump, "ph_up");
  EXPECT_EQ(recovered[0].pulse_ms, 1200);
  EXPECT_EQ(recovered[0].state, DoseState::interrupted);
  EXPECT_NE(recovered[0].error.find("was sent"), std::string::npos) << recovered[0].error;
  EXPECT_EQ(recovered[1].id, 3);
  EXPECT_NE(recovered[1].error.find("was pending"), std::string::npos) << recovered[1].error;
  EXPECT_EQ(h.dose(1)->state, DoseState::done) << "finished doses are left alone";
  EXPECT_EQ(h.dose(2)->state, DoseState::interrupted);
  EXPECT_EQ(count_rows(h.path(), "fills WHERE outcome = 'interrupted'"), 1);
  EXPECT_EQ(count_rows(h.path(), "readings"), 0) << "an unflushed reading is lost, by design";
  EXPECT_TRUE(h.recover_interrupted(kT0 + 130'000).empty()) << "reported once";
}

TEST(HistoryTest, AlarmsCyclesAndFillsAreRecorded) {
  TempDir dir;
  History h({}, dir.path());
  h.alarm_raised(5, "ph_probe_fault", "pH reading at the rail (1023)", kT0);
  h.alarm_acked(5, kT0 + 1000, "hydroctl");
  h.alarm_cleared(5, kT0 + 2000, "reading plausible again");
  EXPECT_THROW(h.alarm_cleared(5, kT0 + 3000, "again"), HistoryError);
  EXPECT_THROW(h.alarm_acked(6, kT0, "nobody"), HistoryError);
  h.cycle_event(kT0, "measuring", "dosing", "ph 4.5 below 5.5");
  const auto fill = h.fill_started(kT0, 18.0, "18.0 L < 19.0 L");
  h.fill_finished(fill, kT0 + 60'000, 20.0, "target_reached");
  EXPECT_THROW(h.fill_finished(fill, kT0, 20.0, "target_reached"), HistoryError);
  EXPECT_THROW(h.fill_finished(fill, kT0, 20.0, "exploded"), HistoryError);

  HistoryQuery q;
  q.since_ms = kT0;
  q.until_ms = kT0 + 60'000;
  q.kinds = {"alarms", "cycles", "fills"};
  const json r = h.query(q);
  EXPECT_FALSE(r.contains("readings"));
  const json& a = r["alarms"].at(0);
  EXPECT_EQ(a["code"], "ph_probe_fault");
  EXPECT_EQ(a["acked_by"], "hydroctl");
  EXPECT_EQ(a["cleared_reason"], "reading plausible again");
  EXPECT_EQ(a["cleared_at"], "2024-05-01T10:00:02.000Z");
  EXPECT_EQ(r["cycles"].at(0)["to"], "dosing");
  EXPECT_EQ(r["fills"].at(0)["outcome"], "target_reached");
  EXPECT_DOUBLE_EQ(r["fills"].at(0)["end_volume_l"].get<double>(), 20.0);
}

TEST(HistoryTest, EventSeqIsMonotonicAcrossRestarts) {
  TempDir dir;
  std::int64_t last = 0;
  for (int run = 0; run < 3; ++run) {
    History h({}, dir.path());
    for (int i = 0; i < 2; ++i) {
      const json e = h.append_event(kT0 + run * 1000 + i,
                                    {{"type", "dose_started"}, {"pump", "ph_up"}, {"seq", 1}});
      EXPECT_GT(e["seq"].get<std::int64_t>(), last);
      last = e["seq"].get<std::int64_t>();
      EXPECT_EQ(e["pump"], "ph_up");
    }
  }
  History h({}, dir.path());
  const auto after = h.events_after(2, 100);
  ASSERT_EQ(after.size(), 4u);
  EXPECT_EQ(after[0]["seq"], 3);
  EXPECT_EQ(after[0]["time"], "2024-05-01T10:00:01.000Z");
  EXPECT_EQ(h.events_after(last, 100).size(), 0u);
  EXPECT_THROW(h.append_event(kT0, json{{"pump", "ph_up"}}), HistoryError);
  EXPECT_THROW(h.append_event(kT0, json::array()), HistoryError);
}

TEST(HistoryTest, PersistentStateRoundTrips) {
  TempDir dir;
  const json state = {{"day", 19844},
                      {"today", {{"ph_up", {{"ms", 1200}, {"ml", 2.4}}}}},
                      {"lockouts", json::array({"ph_up"})},
                      {"next_dose_id", 43}};
  {
    History h({}, dir.path());
    EXPECT_EQ(h.load_state("core"), std::nullopt);
    h.save_state("core", {{"day", 1}});
    h.save_state("core", state);
  }
  History h({}, dir.path());
  EXPECT_EQ(h.load_state("core"), state);
  EXPECT_EQ(h.load_state("other"), std::nullopt);
}

TEST(HistoryTest, RetentionThinsThenDeletesReadingsAndKeepsOpenRecords) {
  TempDir dir;
  HistoryConfig c;
  c.batch_rows = 100'000;
  c.thin_after_days = 7;
  c.thin_interval_s = 300;
  c.retention_days = 365;
  c.record_retention_days = 365;
  const std::int64_t now = kT0;
  History h(c, dir.path());
  for (int i = 0; i < 5; ++i) h.add_reading(reading(now - 400 * kDayMs + i * 60'000, 6, 800, 20));
  // One hour of one-minute readings ten days ago, aligned to a 5-min bucket.
  const std::int64_t old_hour = (now - 10 * kDayMs) / 300'000 * 300'000;
  for (int i = 0; i < 60; ++i) h.add_reading(reading(old_hour + i * 60'000, 6, 800, 20));
  for (int i = 0; i < 10; ++i) h.add_reading(reading(now - kDayMs + i * 60'000, 6, 800, 20));

  h.dose_pending(dose(1, "ph_up", 500, now - 400 * kDayMs));
  h.dose_done(1, now - 400 * kDayMs);
  h.dose_pending(dose(2, "ph_up", 500, now - 400 * kDayMs));  // left pending: kept
  h.alarm_raised(1, "old", "closed", now - 400 * kDayMs);
  h.alarm_cleared(1, now - 399 * kDayMs, "ok");
  h.alarm_acked(1, now - 399 * kDayMs, "hydroctl");
  h.alarm_raised(2, "old_open", "still active", now - 400 * kDayMs);
  h.append_event(now - 400 * kDayMs, {{"type", "cycle"}});

  const auto st = h.apply_retention(now);
  EXPECT_EQ(st.readings_deleted, 5);
  EXPECT_EQ(st.readings_thinned, 60 - 12);
  EXPECT_EQ(st.records_deleted, 3);  // dose 1, alarm 1, the event
  EXPECT_EQ(count_rows(h.path(), "readings"), 12 + 10);
  EXPECT_EQ(count_rows(h.path(), "doses WHERE id = 2"), 1);
  EXPECT_EQ(count_rows(h.path(), "alarms WHERE id = 2"), 1);
  const auto again = h.apply_retention(now);
  EXPECT_EQ(again.readings_thinned + again.readings_deleted + again.records_deleted, 0)
      << "idempotent";
}

std::string open_error(const std::string& state_dir) {
  try {
    History h({}, state_dir);
  } catch (const HistoryError& e) {
    return e.what();
  }
  return "";
}

TEST(HistoryTest, UnusableDatabaseGivesAClearError) {
  TempDir dir;
  {
    std::ofstream(dir.file("history.sqlite")) << "this is not a database, it is a grocery list\n"
                                              << std::string(4096, 'x');
  }
  auto msg = open_error(dir.path());
  EXPECT_NE(msg.find(dir.file("history.sqlite")), std::string::npos) << msg;
  EXPECT_NE(msg.find("not a database"), std::string::npos) << msg;

  msg = open_error(dir.file("missing-dir"));
  EXPECT_NE(msg.find("cannot open"), std::string::npos) << msg;
  EXPECT_NE(msg.find("missing-dir/history.sqlite"), std::string::npos) << msg;

  // A state "directory" that is a file.
  { std::ofstream(dir.file("plain-file")) << "x"; }
  msg = open_error(dir.file("plain-file"));
  EXPECT_NE(msg.find("cannot open"), std::string::npos) << msg;

  TempDir newer;
  { History h({}, newer.path()); }
  exec_sql(newer.file("history.sqlite"), "UPDATE schema_version SET version = 99");
  msg = open_error(newer.path());
  EXPECT_NE(msg.find("schema version 99 is newer"), std::string::npos) << msg;
}

// hydrod runs as its own user; a state file owned by someone else must be
// refused by name at startup, not fail on the first dose. Root can write any
// file, so as root the check runs in a child that drops to "nobody".
TEST(HistoryTest, ReadOnlyDatabaseGivesAClearError) {
  TempDir dir;
  { History h({}, dir.path()); }
  namespace fs = std::filesystem;
  fs::permissions(dir.path(), fs::perms::owner_all | fs::perms::group_read |
                                  fs::perms::group_exec | fs::perms::others_read |
                                  fs::perms::others_exec);
  for (const auto* f : {"history.sqlite", "history.sqlite-wal", "history.sqlite-shm"}) {
    if (fs::exists(dir.file(f))) {
      fs::permissions(dir.file(f),
                      fs::perms::owner_read | fs::perms::group_read | fs::perms::others_read);
    }
  }
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    close(fds[0]);
    if (geteuid() == 0 && setuid(65534) != 0) std::_Exit(3);
    const auto msg = open_error(dir.path());
    (void)!write(fds[1], msg.data(), msg.size());
    std::_Exit(0);
  }
  close(fds[1]);
  std::string msg;
  char buf[512];
  for (ssize_t n; (n = read(fds[0], buf, sizeof buf)) > 0;) msg.append(buf, static_cast<std::size_t>(n));
  close(fds[0]);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "child could not drop privileges";
  EXPECT_NE(msg.find(dir.file("history.sqlite")), std::string::npos) << msg;
  EXPECT_NE(msg.find("read-only"), std::string::npos) << msg;
}

}  // namespace
}  // namespace hydro::history::test
