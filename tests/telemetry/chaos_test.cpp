// Chaos: hydrod on mega-sim (the real firmware) with its mosquitto, hit in
// random order by kill -9 (also mid-PULSE), Mega resets, pulled links,
// broker restarts, stalls (SIGSTOP for 6-10 s: past the firmware's host
// timeout, so it latches FAILSAFE) and another process holding the history's
// write lock for 10 s. After every round the invariants are checked:
//   - every relay activation mega-sim counted is a dose in the ledger, and no
//     pump ran longer than the ledger says (interrupted doses count in full);
//   - no daily cap exceeded;
//   - the SQLite history passes integrity_check;
//   - after a kill, every relay is off within the firmware's host timeout
//     (simulated time);
//   - no MQTT event lost: every event in the history reaches a subscriber;
//   - after a stall, a manual dose pumps, or is refused with a reason: never
//     ok with nothing pumped.
// HYDRO_CHAOS_SEED and HYDRO_CHAOS_ROUNDS repeat or lengthen a run
// (scripts/chaos.sh); ctest runs a short one.
#include <sqlite3.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <iterator>
#include <iostream>
#include <map>
#include <random>
#include <set>
#include <vector>

#include "hydro/simtest/mega_sim.hpp"
#include "hydrod_process.hpp"
#include "support.hpp"

namespace hydro::telemetry::test {
namespace {

using nlohmann::json;

const std::string kEventTopic = "hydroctl/chaos/event";
constexpr double kHostTimeoutS = 5.0;  // commands.def host_timeout_ms

std::uint64_t env_or(const char* name, std::uint64_t fallback) {
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' ? std::strtoull(v, nullptr, 10) : fallback;
}

std::string integrity(const std::string& db_file) {
  sqlite3* db = nullptr;
  std::string out = "cannot open";
  if (sqlite3_open_v2(db_file.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db, "PRAGMA integrity_check", -1, &st, nullptr) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW)
      out = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
    sqlite3_finalize(st);
  }
  sqlite3_close(db);
  return out;
}

bool any_relay_on(const json& state) {
  for (const auto& [pump, on] : state["relays"].items())
    if (on.get<bool>()) return true;
  return false;
}

class Chaos {
 public:
  Chaos()
      : sub_(broker_.url(), ClientOptions{"chaos-watcher", "", "", ""}),
        sim_(simtest::MegaSimOptions().with_speed(1).with_args(
            {"--ph", "4.5", "--tds-ppm", "300", "--mix-tau-s", "2", "--seed", "11"})) {
    sub_.subscribe(kEventTopic, 1);
    fs::create_symlink(sim_.pty_path(), dir_.path / "ttyMEGA");
    d_ = std::make_unique<apptest::HydrodProcess>(
        dir_.path.string(), json{{"mqtt",
                                  {{"enabled", true},
                                   {"url", broker_.url()},
                                   {"device_id", "chaos"},
                                   {"reconnect_min_s", 1},
                                   {"reconnect_max_s", 2},
                                   {"homeassistant", {{"enabled", false}}}}}});
  }
  ~Chaos() {
    if (::testing::Test::HasFailure()) std::cerr << d_->log();
  }

  void kill9(bool mid_pulse) {
    if (mid_pulse) {
      sim_.control({{"cmd", "set"}, {"ph", 4.2}});  // something to dose
      for (int i = 0; i < 200 && !any_relay_on(sim_.state()); ++i)
        std::this_thread::sleep_for(100ms);
    }
    const json at_kill = sim_.state();
    d_->signal(SIGKILL);
    while (d_->running()) std::this_thread::sleep_for(10ms);
    // The firmware alone must turn everything off: no valid frame for 5 s.
    json s = sim_.state();
    while (any_relay_on(s) && s["sim_time_s"].get<double>() - at_kill["sim_time_s"].get<double>() < 30)
      s = sim_.control({{"cmd", "wait"}, {"for_s", 0.1}});
    const double off_after = s["sim_time_s"].get<double>() - at_kill["sim_time_s"].get<double>();
    if (any_relay_on(at_kill)) {
      ++kills_mid_pulse_;
      // One 30 ms ping period of slack on top of the host timeout.
      EXPECT_LE(off_after, kHostTimeoutS + 0.5) << "relays still on " << off_after << " s after kill";
      worst_off_s_ = std::max(worst_off_s_, off_after);
    }
    d_->start();
  }
  void reset_mega() { sim_.control({{"cmd", "reset"}}); }
  void pull_link() {
    fs::remove(dir_.path / "ttyMEGA");
    std::this_thread::sleep_for(3s);
    fs::create_symlink(sim_.pty_path(), dir_.path / "ttyMEGA");
  }
  void stall(std::chrono::milliseconds for_ms) {
    d_->signal(SIGSTOP);
    std::this_thread::sleep_for(for_ms);
    d_->signal(SIGCONT);
  }
  void lock_history(std::chrono::seconds for_s) {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(d_->db_path().c_str(), &db), SQLITE_OK);
    sqlite3_busy_timeout(db, 5000);
    ASSERT_EQ(sqlite3_exec(db, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr), SQLITE_OK);
    std::this_thread::sleep_for(for_s);
    EXPECT_EQ(sqlite3_exec(db, "COMMIT", nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(db);
  }
  // A manual dose either runs (the relay's on-time grows) or is refused with
  // a reason. The cycle may hold the pump (busy, locked out) for a while.
  void check_a_dose_is_honest() {
    const double before = sim_.state()["on_time_ms"]["ph_down"].get<double>();
    // The FAILSAFE is being cleared and the cycle measures afresh: a dose is
    // refused (by name) for a few seconds, then runs.
    json r;
    for (int i = 0; i < 20; ++i) {
      r = d_->request({{"cmd", "dose"}, {"pump", "ph_down"}, {"ms", 100}});
      if (r["ok"] == true) break;
      EXPECT_FALSE(r["error"]["message"].get<std::string>().empty()) << r;
      std::this_thread::sleep_for(500ms);
    }
    if (r["ok"] != true) {
      refused_after_stall_.push_back(r["error"]["message"].get<std::string>());
      return;
    }
    ++honest_doses_;
    double after = before;
    for (int i = 0; i < 50 && after < before + 80; ++i) {
      std::this_thread::sleep_for(100ms);
      after = sim_.state()["on_time_ms"]["ph_down"].get<double>();
    }
    EXPECT_GE(after, before + 80) << "dose answered ok but nothing pumped: " << r;
  }
  void restart_broker() {
    broker_.stop();
    std::this_thread::sleep_for(2s);
    broker_.start();
  }

  void check_invariants(int round) {
    SCOPED_TRACE("round " + std::to_string(round));
    json last;
    ASSERT_TRUE(d_->wait_for([](const json& s) { return s["link"]["up"] == true; }, 60s, &last))
        << last.dump();
    // Let a pulse in flight finish so the ledger and the relays agree.
    for (int i = 0; i < 100 && any_relay_on(sim_.state()); ++i) std::this_thread::sleep_for(100ms);
    const json sim = sim_.state();
    const auto h = d_->request({{"cmd", "history"}, {"kinds", {"doses", "events"}}, {"limit", 100000}});
    ASSERT_EQ(h["ok"], true) << h;
    std::map<std::string, int> doses;
    std::map<std::string, double> ledger_ms;
    for (const auto& dose : h["result"]["doses"]) {
      const auto st = dose["state"].get<std::string>();
      if (st == "rejected") continue;  // the firmware refused it: nothing ran
      ++doses[dose["pump"]];
      ledger_ms[dose["pump"]] += dose["pulse_ms"].get<double>();
    }
    for (const char* pump : {"ph_up", "ph_down", "ab_mix", "water"}) {
      EXPECT_LE(sim["activations"][pump].get<int>(), doses[pump]) << pump << ": a relay ran without a ledger entry";
      // 20 ms per dose: the MCU's tick against the requested length.
      EXPECT_LE(sim["on_time_ms"][pump].get<double>(), ledger_ms[pump] + 20.0 * doses[pump]) << pump;
    }
    const json status = d_->status();
    // The default per-day caps (core/config.hpp): the test config keeps them.
    const json caps = json{{"ph_up", 20000}, {"ph_down", 20000}, {"ab_mix", 60000}, {"water", 1800000}};
    for (const auto& [pump, cap] : caps.items())
      EXPECT_LE(status["today"][pump]["ms"].get<double>(), cap.get<double>()) << pump;
    EXPECT_EQ(integrity(d_->db_path()), "ok");
    // Every event of the history reaches the subscriber once the broker is back.
    std::set<std::int64_t> want;
    for (const auto& e : h["result"]["events"]) want.insert(e["seq"].get<std::int64_t>());
    const auto deadline = std::chrono::steady_clock::now() + 60s;
    while (!std::includes(received_.begin(), received_.end(), want.begin(), want.end()) &&
           std::chrono::steady_clock::now() < deadline) {
      if (auto m = sub_.wait(kEventTopic, 1s)) received_.insert(json::parse((*m)->to_string())["seq"].get<std::int64_t>());
    }
    std::vector<std::int64_t> missing;
    std::set_difference(want.begin(), want.end(), received_.begin(), received_.end(), std::back_inserter(missing));
    EXPECT_TRUE(missing.empty()) << missing.size() << " events never arrived, first seq " << missing.front();
    total_doses_ = 0;
    for (const auto& [p, n] : doses) total_doses_ += n;
  }

  TempDir dir_;
  Broker broker_;
  Client sub_;
  simtest::MegaSim sim_;
  std::unique_ptr<apptest::HydrodProcess> d_;
  std::set<std::int64_t> received_;
  int kills_mid_pulse_ = 0;
  double worst_off_s_ = 0;
  int total_doses_ = 0;
  int honest_doses_ = 0;
  std::vector<std::string> refused_after_stall_;
};

TEST(Chaos, RandomKillsResetsPullsAndBrokerRestartsKeepEveryInvariant) {
  const auto seed = env_or("HYDRO_CHAOS_SEED", 1);
  const auto rounds = static_cast<int>(env_or("HYDRO_CHAOS_ROUNDS", 6));
  std::mt19937_64 rng(seed);
  // HYDRO_CHAOS_FAULTS=stall,history_locked: only those (scripts/chaos.sh).
  std::vector<int> faults = {0, 1, 2, 3, 4, 5, 6};
  if (const char* only = std::getenv("HYDRO_CHAOS_FAULTS"); only && *only) {
    const std::string list = std::string(",") + only + ",";
    const char* names[] = {"kill9", "kill9_mid_pulse", "mega_reset", "link_pulled",
                           "stall", "history_locked", "broker_restart"};
    faults.clear();
    for (int f = 0; f < 7; ++f)
      if (list.find(std::string(",") + names[f] + ",") != std::string::npos) faults.push_back(f);
    ASSERT_FALSE(faults.empty()) << "HYDRO_CHAOS_FAULTS names none of the faults: " << only;
  }
  Chaos c;
  std::map<std::string, int> done;
  for (int round = 1; round <= rounds; ++round) {
    // Keep the reservoir off band so there is dosing to interrupt.
    c.sim_.control({{"cmd", "set"}, {"ph", round % 2 == 0 ? 8.8 : 4.4}, {"tds_ppm", 400}});
    std::this_thread::sleep_for(std::chrono::seconds(2 + rng() % 6));
    const char* what = nullptr;
    bool stalled = false;
    switch (faults[rng() % faults.size()]) {
      case 0: what = "kill -9"; c.kill9(false); break;
      case 1: what = "kill -9 mid-PULSE"; c.kill9(true); break;
      case 2: what = "Mega reset"; c.reset_mega(); break;
      case 3: what = "link pulled"; c.pull_link(); break;
      case 4: what = "stall"; stalled = true; c.stall(std::chrono::milliseconds(6000 + rng() % 4001)); break;
      case 5: what = "history locked"; c.lock_history(10s); break;
      default: what = "broker restart"; c.restart_broker(); break;
    }
    ++done[what];
    c.check_invariants(round);
    if (stalled) c.check_a_dose_is_honest();
    if (::testing::Test::HasFatalFailure()) return;
  }
  std::cout << "chaos: seed " << seed << ", " << rounds << " rounds:";
  for (const auto& [what, n] : done) std::cout << " " << what << " x" << n << ";";
  std::cout << " " << c.total_doses_ << " doses, " << c.received_.size() << " events received, "
            << c.kills_mid_pulse_ << " kills with a relay on, relays off after at most "
            << c.worst_off_s_ << " s (simulated), " << c.honest_doses_
            << " doses after a stall pumped";
  for (const auto& why : c.refused_after_stall_) std::cout << "; refused after a stall: " << why;
  std::cout << "\n";
  EXPECT_EQ(c.d_->stop(), 0);
}

}  // namespace
}  // namespace hydro::telemetry::test
