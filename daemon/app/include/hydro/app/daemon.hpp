#pragma once
// hydrod's wiring on one io_context. The Daemon opens the state directory and
// the history, restores the core, starts the link, the control socket,
// telemetry and the timers, and shuts them down. Its jobs live beside it:
//   Executor           the core's actions: history rows, events, PULSE/STOP;
//   Dispatcher         operator commands from the socket and telemetry;
//   CalibrationService the `calibrate` sessions and the saved calibration;
//   Grower             the crop profile in force and probe health;
//   reload.hpp         what a reload may change, parsed once and compared typed.
#include <utility>  // Boost 1.74 Asio in C++20 needs it first

#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <nlohmann/json.hpp>

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "hydro/alerts/send.hpp"
#include "hydro/app/calibration_service.hpp"
#include "hydro/config/hydrod.hpp"
#include "hydro/app/control_server.hpp"
#include "hydro/app/dispatcher.hpp"
#include "hydro/app/executor.hpp"
#include "hydro/app/grower.hpp"
#include "hydro/app/reload.hpp"
#include "hydro/core/controller.hpp"
#include "hydro/history/history.hpp"
#include "hydro/history/writer.hpp"
#include "hydro/app/loop_lag.hpp"
#include "hydro/history/query_worker.hpp"
#include "hydro/history/retention_worker.hpp"
#include "hydro/history/retention_worker.hpp"
#include "hydro/link/link.hpp"
#include "hydro/telemetry/telemetry.hpp"

namespace hydro::app {

class AlertService;
class BackupService;

class Daemon {
 public:
  Daemon(boost::asio::io_context& io, std::string config_file, Overrides overrides,
         HydrodConfig config);
  ~Daemon();
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  // Opens the state directory and history, restores the core's state
  // (counting doses a crash interrupted), then starts the link, the socket,
  // telemetry and the timers. Throws std::runtime_error on a fatal problem.
  void start();
  // STOP to the firmware, flush history, telemetry offline; then `done`.
  void shutdown(std::function<void()> done);
  // The dispatcher shared by the control socket and telemetry (remote).
  nlohmann::json handle(const nlohmann::json& request, const Origin& origin = {});
  // SIGHUP and the `reload` command: every error, empty when applied.
  std::vector<std::string> reload();

  [[nodiscard]] nlohmann::json state_json();
  // One line for systemd's STATUS=.
  [[nodiscard]] std::string status_line();
  // Called whenever status_line() may have changed.
  void on_status_change(std::function<void(const std::string&)> fn) {
    status_listener_ = std::move(fn);
  }

 private:
  void restore_core(const core::Now& n);
  void start_alerts(const core::Now& n);
  void reload_alerts(const core::Now& n);
  alerts::SendResult blynk_alert(const alerts::BlynkEvent& e, int timeout_s);
  void start_services();
  void notify_status();
  void sample();
  void on_link_up(const link::HelloInfo& hello, const link::StatusInfo& status);
  void on_link_down(const std::string& reason);
  void on_link_event(const link::Event& event);
  void recover_failsafe(const std::string& why);
  void start_retention();
  void watch_lag();
  void every(boost::asio::steady_timer& timer, std::function<std::chrono::milliseconds()> period,
             std::function<void()> job);

  boost::asio::io_context& io_;
  std::string config_file_;
  Overrides overrides_;
  HydrodConfig config_;

  std::unique_ptr<history::Writer> history_;  // owns the History, on its own thread
  std::unique_ptr<CalibrationService> calibration_;
  std::unique_ptr<core::Controller> controller_;
  std::unique_ptr<link::Link> link_;
  std::unique_ptr<Executor> executor_;
  std::unique_ptr<Grower> grower_;
  std::unique_ptr<history::QueryWorker> queries_;
  // Before the dispatcher, which refers to it; joins a backup in progress.
  std::unique_ptr<BackupService> backups_;
  std::unique_ptr<Dispatcher> dispatcher_;
  std::unique_ptr<ControlServer> server_;
  std::unique_ptr<telemetry::Telemetry> telemetry_;
  std::unique_ptr<history::RetentionWorker> retention_;
  std::unique_ptr<AlertService> alerts_;  // null without alerts.channels

  boost::asio::steady_timer sample_timer_, tick_timer_, flush_timer_, retention_timer_,
      stop_timer_, failsafe_timer_, lag_timer_;
  LoopLag loop_lag_;
  // The firmware is latched in FAILSAFE while the link is up; the core sees
  // the link as down until CLEAR is confirmed.
  bool failsafe_latched_ = false;
  bool read_in_flight_ = false;
  std::string last_status_line_;
  std::function<void(const std::string&)> status_listener_;
  bool stopping_ = false;
};

}  // namespace hydro::app
