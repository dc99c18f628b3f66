// What a restart counts (issue 20, item 6): the saved state, a real SQLite
// history, and the core's on_start, as Daemon::restore_core runs them.
#include <gtest/gtest.h>

#include <string>

#include "../history/temp_db.hpp"
#include "hydro/core/controller.hpp"
#include "hydro/history/history.hpp"
#include "restore.hpp"

namespace hydro::app {
namespace {

constexpr std::int64_t kWall = 1714543200000;  // 2024-05-01T06:00:00Z

history::DoseRecord dose(std::int64_t id, int ms, std::int64_t at) {
  return history::test::dose(id, "ph_up", ms, at);
}

core::ControllerConfig cap_6000() {
  core::ControllerConfig c;
  c.dosing.pumps[core::index(core::Pump::ph_up)].max_day_ms = 6000;
  return c;
}

// The run: the state saved after dose 2 (4,000 ms), the saves after
// it failed; dose 3 (1,000 ms) was recorded and sent, dose 4 (500 ms) ran
// in full, dose 5 was refused by the firmware (refunded), then a crash.
TEST(Restore, DosesNewerThanTheSavedStateCountAgainstTheDailyCap) {
  history::test::TempDir dir;
  {
    history::History h(history::HistoryConfig{}, dir.path());
    core::PersistentState ps;
    ps.day = core::local_day({0, kWall, 0});
    ps.last_dose_id = 2;
    ps.today[core::index(core::Pump::ph_up)] = {4000, 222.4};
    h.save_state(history::kCoreStateKey, core::to_json(ps));
    for (std::int64_t id = 1; id <= 2; ++id) {
      h.dose_pending(dose(id, 2000, kWall - 60'000 + id));
      h.dose_done(id, kWall - 50'000);
    }
    h.dose_pending(dose(3, 1000, kWall - 3000));
    h.dose_sent(3, kWall - 2900);
    h.dose_pending(dose(4, 500, kWall - 2000));
    h.dose_done(4, kWall - 1000);
    h.dose_pending(dose(5, 300, kWall - 900));
    h.dose_rejected(5, kWall - 800, "ERR PULSE busy");
  }  // the crash: nothing more is saved
  history::History h(history::HistoryConfig{}, dir.path());
  auto restored = restore_from(h, kWall);
  core::Controller c(
      cap_6000(), [](double, double) { return core::FisOutput{}; }, std::move(restored.state));
  const core::Now now{1000, kWall, 0};
  c.on_start(now, restored.pending);
  EXPECT_EQ(c.persistent().today[core::index(core::Pump::ph_up)].ms, 5500);
  EXPECT_EQ(c.persistent().last_dose_id, 5) << "dose ids never repeat";
  c.on_link(now, true);
  const auto over = c.manual_dose(now, core::Pump::ph_up, 600);
  EXPECT_FALSE(over.ok);
  EXPECT_NE(over.error.find("today's cap"), std::string::npos) << over.error;
}

// A saved state older than a whole day of doses: the old ones count nothing
// today, and the id floor is still the newest recorded.
TEST(Restore, OldDosesAboveTheSavedStateOnlyRaiseTheIdFloor) {
  history::test::TempDir dir;
  {
    history::History h(history::HistoryConfig{}, dir.path());
    for (std::int64_t id = 1; id <= 3; ++id) {
      h.dose_pending(dose(id, 2000, kWall - 3 * 86'400'000LL + id));
      h.dose_done(id, kWall - 3 * 86'400'000LL + 10 + id);
    }
  }
  history::History h(history::HistoryConfig{}, dir.path());
  auto restored = restore_from(h, kWall);
  core::Controller c(
      cap_6000(), [](double, double) { return core::FisOutput{}; }, std::move(restored.state));
  c.on_start({1000, kWall, 0}, restored.pending);
  EXPECT_EQ(c.persistent().today[core::index(core::Pump::ph_up)].ms, 0);
  EXPECT_EQ(c.persistent().last_dose_id, 3);
}

}  // namespace
}  // namespace hydro::app
