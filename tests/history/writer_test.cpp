// history::Writer against a real SQLite file: writes leave the caller at once,
// land in order under the ids handed out, and a dose's record reports back
// only once it is durable, even while another connection holds the lock.
#include <sqlite3.h>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <thread>

#include "hydro/history/writer.hpp"
#include "temp_db.hpp"

namespace hydro::history::test {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

// Stands in for the loop: callbacks the writer posts run when the test asks.
class Loop {
 public:
  Writer::Post post() {
    return [this](std::function<void()> f) {
      {
        std::lock_guard lk(mu_);
        posted_.push_back(std::move(f));
      }
      cv_.notify_all();
    };
  }
  // Runs posted callbacks until `done` holds (false after 20 s).
  bool run_until(const std::function<bool()>& done) {
    const auto deadline = std::chrono::steady_clock::now() + 20s;
    while (!done()) {
      std::unique_lock lk(mu_);
      if (!cv_.wait_until(lk, deadline, [&] { return !posted_.empty(); })) return false;
      auto f = std::move(posted_.front());
      posted_.pop_front();
      lk.unlock();
      f();
    }
    return true;
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> posted_;
};

Reading reading(std::int64_t wall_ms) {
  Reading r;
  r.wall_ms = wall_ms;
  r.ph = 6.0;
  return r;
}

DoseRecord pending(std::int64_t id) {
  DoseRecord d;
  d.id = id;
  d.pump = "ph_up";
  d.pulse_ms = 500;
  d.volume_ml = 1.0;
  d.reason = "manual";
  d.created_ms = 1'000;
  return d;
}

struct Fixture {
  TempDir dir;
  Loop loop;
  std::vector<std::string> errors;
  std::mutex errors_mu;
  std::unique_ptr<Writer> writer = std::make_unique<Writer>(
      std::make_unique<History>(HistoryConfig{}, dir.path()), loop.post(),
      [this](const char* what, const std::string& e) {
        std::lock_guard lk(errors_mu);
        errors.push_back(std::string(what) + ": " + e);
      });
  std::string db() const { return writer->path(); }
};

TEST(Writer, IdsHandedOutAreTheOnesTheRowsGetAndCarryOnAfterARestart) {
  Fixture f;
  const auto e1 = f.writer->append_event(1'000, {{"type", "cycle"}});
  const auto e2 = f.writer->append_event(2'000, {{"type", "cycle"}});
  EXPECT_EQ(e1["seq"], 1);
  EXPECT_EQ(e2["seq"], 2);
  EXPECT_EQ(e2["time"], "1970-01-01T00:00:02.000Z");
  EXPECT_EQ(f.writer->fill_started(3'000, 18.0, "18.0 L < 19.0 L"), 1);
  EXPECT_THROW(f.writer->append_event(1'000, {{"no_type", 1}}), HistoryError);
  const auto stored = f.writer->events_after(0, 10);  // waits for the writer
  ASSERT_EQ(stored.size(), 2u);
  EXPECT_EQ(stored[1]["seq"], 2);
  EXPECT_EQ(count_rows(f.db(), "fills WHERE id=1 AND outcome='running'"), 1);

  // A new writer on the same file (a restart) goes on from the counters,
  // even past rows deleted since.
  f.writer->call([](History& h) { h.apply_retention(10'000LL * 86'400'000); });
  const auto path = f.dir.path();
  f.writer.reset();
  Loop loop;
  Writer again(std::make_unique<History>(HistoryConfig{}, path), loop.post(),
               [](const char*, const std::string&) {});
  EXPECT_EQ(again.append_event(4'000, {{"type", "cycle"}})["seq"], 3);
  EXPECT_EQ(again.fill_started(4'000, 18.0, "again"), 2);
}

// The trigger: an operator's sqlite3 shell holding BEGIN IMMEDIATE.
// The loop's calls return at once (this test holds the lock on its own
// thread, so a call that waited for it would never return), the dose is
// reported only once it is on disk, and nothing queued meanwhile is lost.
TEST(Writer, AnExternalWriteLockDelaysTheWritesButNeverTheCaller) {
  Fixture f;
  sqlite3* shell = nullptr;
  ASSERT_EQ(sqlite3_open(f.db().c_str(), &shell), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(shell, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr), SQLITE_OK);

  std::optional<std::string> recorded;
  f.writer->alarm_raised(1, "sensor_ph", "pH stuck", 1'000);
  f.writer->dose_pending(pending(1), [&](std::string e) { recorded = std::move(e); });
  for (int i = 0; i < 50; ++i) f.writer->append_event(1'000 + i, {{"type", "cycle"}});
  for (int i = 0; i < 50; ++i) f.writer->add_reading(reading(1'000 + i));
  f.writer->flush();
  // Held past SQLite's 2 s busy timeout, so the first write fails once.
  std::this_thread::sleep_for(2500ms);
  EXPECT_FALSE(recorded) << "the dose was reported before its record could be written";
  EXPECT_GT(f.writer->queued(), 0u);
  // The daemon refuses new doses at once meanwhile, saying why.
  ASSERT_TRUE(f.writer->failing());
  EXPECT_NE(f.writer->failing()->find("database is locked"), std::string::npos)
      << *f.writer->failing();

  ASSERT_EQ(sqlite3_exec(shell, "COMMIT", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(shell);
  bool all_written = false;
  f.writer->after_queued([&] { all_written = true; });
  ASSERT_TRUE(f.loop.run_until([&] { return all_written; }));
  // The alarm went first and waited out the lock (retried, not dropped);
  // the dose, behind it, was written once the lock was gone.
  ASSERT_TRUE(recorded);
  EXPECT_EQ(*recorded, "");
  EXPECT_FALSE(f.writer->failing());
  EXPECT_EQ(count_rows(f.db(), "doses WHERE id=1 AND state='pending'"), 1);
  EXPECT_EQ(count_rows(f.db(), "alarms"), 1);
  EXPECT_EQ(count_rows(f.db(), "events"), 50);
  EXPECT_EQ(count_rows(f.db(), "readings"), 50);
  std::lock_guard lk(f.errors_mu);
  ASSERT_EQ(f.errors.size(), 1u);
  EXPECT_NE(f.errors[0].find("alarm: "), std::string::npos) << f.errors[0];
  EXPECT_NE(f.errors[0].find("waiting for the lock"), std::string::npos) << f.errors[0];
}

TEST(Writer, ADoseThatCannotBeRecordedIsReportedWithTheReason) {
  Fixture f;
  std::vector<std::string> results;
  for (int i = 0; i < 2; ++i)  // the same id twice: the second insert fails
    f.writer->dose_pending(pending(7), [&](std::string e) { results.push_back(std::move(e)); });
  ASSERT_TRUE(f.loop.run_until([&] { return results.size() == 2; }));
  EXPECT_EQ(results[0], "");
  EXPECT_NE(results[1].find("UNIQUE"), std::string::npos) << results[1];
}

TEST(Writer, AFailedWriteIsReportedAndTheNextOnesGoOn) {
  Fixture f;
  f.writer->dose_sent(99, 1'000);  // no such dose
  f.writer->cycle_event(1'000, "idle", "measuring", "");
  bool done = false;
  f.writer->after_queued([&] { done = true; });
  ASSERT_TRUE(f.loop.run_until([&] { return done; }));
  std::lock_guard lk(f.errors_mu);
  ASSERT_EQ(f.errors.size(), 1u);
  EXPECT_NE(f.errors[0].find("dose sent: dose 99: cannot mark sent: no such dose"),
            std::string::npos)
      << f.errors[0];
  EXPECT_EQ(count_rows(f.db(), "cycles"), 1);
}

TEST(Writer, DestroyingItWritesEverythingQueued) {
  Fixture f;
  const auto db = f.db();
  for (int i = 0; i < 200; ++i) f.writer->append_event(1'000 + i, {{"type", "cycle"}});
  f.writer->add_reading(reading(5'000));
  f.writer->save_state("k", json{{"v", 1}});
  f.writer.reset();
  EXPECT_EQ(count_rows(db, "events"), 200);
  EXPECT_EQ(count_rows(db, "readings"), 1);
  EXPECT_EQ(count_rows(db, "kv WHERE key='k'"), 1);
}

}  // namespace
}  // namespace hydro::history::test
