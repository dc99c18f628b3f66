#pragma once
// The end-to-end rig shared by the tests that run a real hydrod against
// mega-sim (the real firmware over a pty) with a real SQLite history.
#include <gtest/gtest.h>

#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "hydro/simtest/mega_sim.hpp"
#include "hydrod_process.hpp"

namespace hydro::apptest {

using hydro::simtest::MegaSim;
using hydro::simtest::MegaSimOptions;
using nlohmann::json;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

inline std::unique_ptr<MegaSim> start_sim(std::vector<std::string> args) {
  args.insert(args.end(), {"--mix-tau-s", "2", "--seed", "7"});
  return std::make_unique<MegaSim>(MegaSimOptions().with_speed(1).with_args(std::move(args)));
}

inline double on_time_ms(MegaSim& sim, const char* pump) {
  return sim.state()["on_time_ms"][pump].get<double>();
}

inline bool has_alarm(const json& status, const std::string& code_prefix) {
  for (const auto& a : status["alarms"])
    if (a["code"].get<std::string>().rfind(code_prefix, 0) == 0) return true;
  return false;
}

// One pH calibration point, once the probe has settled in the buffer.
inline void calibration_point(HydrodProcess& d, double ph) {
  json reply;
  for (int i = 0; i < 60; ++i) {
    reply = d.request({{"cmd", "calibrate"}, {"sensor", "ph"}, {"action", "point"}, {"value", ph}});
    if (reply["ok"] == true) return;
    std::this_thread::sleep_for(500ms);
  }
  FAIL() << "no settled point at pH " << ph << ": " << reply.dump();
}

// A temp dir with the symlink hydrod opens as its serial port, pointed at a
// mega-sim pty; re-pointing it is how a test "plugs in" another Mega.
class Rig {
 public:
  explicit Rig(std::unique_ptr<MegaSim> sim) : dir_(hydro::apptest::make_temp_dir("hydro-e2e")) {
    plug(std::move(sim));
  }
  ~Rig() {
    if (hydrod_) log_ += hydrod_->log();
    hydrod_.reset();
    sim_.reset();
    if (::testing::Test::HasFailure() && !log_.empty()) std::cerr << log_;
    fs::remove_all(dir_);
  }
  void plug(std::unique_ptr<MegaSim> sim) {
    sim_ = std::move(sim);
    const auto link = fs::path(dir_) / "ttyMEGA";
    fs::remove(link);
    if (sim_) fs::create_symlink(sim_->pty_path(), link);
  }
  HydrodProcess& start_hydrod(const json& patch = json::object()) {
    hydrod_ = std::make_unique<HydrodProcess>(dir_, patch);
    return *hydrod_;
  }
  // Keeps the log for a failure report after the process object is gone.
  void stop_hydrod() {
    if (!hydrod_) return;
    EXPECT_EQ(hydrod_->stop(), 0);
    log_ += hydrod_->log();
    hydrod_.reset();
  }
  HydrodProcess& hydrod() { return *hydrod_; }
  MegaSim& sim() { return *sim_; }

 private:
  std::string dir_;
  std::unique_ptr<MegaSim> sim_;
  std::unique_ptr<HydrodProcess> hydrod_;
  std::string log_;
};

}  // namespace hydro::apptest
