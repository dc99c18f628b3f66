#pragma once
// Operator commands, from the control socket and (remote) from telemetry:
// each request is parsed by the one command table (requests.hpp), then its
// command is carried out on the core. `history` from the socket runs on the
// query worker and replies later, so it never holds up the loop.
#include <utility>  // Boost 1.74 Asio in C++20 needs it first

#include <boost/asio/io_context.hpp>
#include <nlohmann/json.hpp>

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "hydro/app/calibration_service.hpp"
#include "hydro/config/hydrod.hpp"
#include "hydro/app/control_server.hpp"
#include "hydro/app/executor.hpp"
#include "hydro/app/grower.hpp"
#include "hydro/app/rate_limit.hpp"
#include "hydro/app/requests.hpp"
#include "hydro/core/controller.hpp"
#include "hydro/history/writer.hpp"
#include "hydro/history/query_worker.hpp"

namespace hydro::app {

class AlertService;
class BackupService;

// What the commands act on. References outlive the dispatcher (the Daemon
// owns them all).
struct DispatcherParts {
  boost::asio::io_context& io;
  const HydrodConfig& config;  // the running one; a reload changes it in place
  const std::string& config_file;
  core::Controller& controller;
  Executor& executor;
  CalibrationService& calibration;
  Grower& grower;
  history::Writer& history;
  history::QueryWorker& queries;
  std::function<core::Now()> clock;
  std::function<nlohmann::json()> state;             // the `status` result
  std::function<bool()> link_up;
  std::function<std::vector<std::string>()> reload;  // errors; empty when applied
  // Null without alert channels; a reload may create or drop it.
  std::function<AlertService*()> alerts;
  BackupService& backups;
};

class Dispatcher {
 public:
  explicit Dispatcher(DispatcherParts parts) : p_(std::move(parts)) {}

  nlohmann::json handle(const nlohmann::json& request, const Origin& origin = {});
  // `passed`: the file the client sent with the request (a backup's archive).
  void handle_async(const nlohmann::json& request, ControlServer::Reply reply,
                    ControlServer::Passed passed = nullptr);
  // From now on every command is refused: hydrod is shutting down.
  void stop() { stopping_ = true; }

 private:
  nlohmann::json dispatch(const ParsedRequest& parsed);
  void query(const nlohmann::json& id, const HistoryCmd& cmd, ControlServer::Reply reply);
  void submit_query(const nlohmann::json& id, const HistoryCmd& cmd, ControlServer::Reply reply);
  nlohmann::json execute(const nlohmann::json& id, const Command& command);
  nlohmann::json command_result(const nlohmann::json& id, core::Controller::CommandResult r,
                                nlohmann::json result);
  // The dose's reply waits for its fate when `settled` is given (the
  // control socket): ok only once the firmware took the PULSE.
  nlohmann::json dose(const nlohmann::json& id, const DoseCmd& cmd,
                      ControlServer::Reply* settled = nullptr);
  nlohmann::json ack(const nlohmann::json& id, const AckCmd& cmd);
  nlohmann::json set_band(const nlohmann::json& id, const SetBandCmd& cmd);
  nlohmann::json calibrate(const nlohmann::json& id, const CalibrateCmd& cmd);
  nlohmann::json tune_reset(const nlohmann::json& id, const TuneResetCmd& cmd);
  nlohmann::json bottle(const nlohmann::json& id, const BottleCmd& cmd);
  nlohmann::json reload(const nlohmann::json& id);
  // Replies once the archive is written (BackupService, off the loop).
  void backup(const nlohmann::json& id, ControlServer::Passed file, ControlServer::Reply reply);
  // Without `settled` (MQTT: the reply cannot wait) it says the test started;
  // with it (the socket) the reply carries each channel's outcome.
  nlohmann::json alerts_test(const nlohmann::json& id, const AlertsTestCmd& cmd,
                             ControlServer::Reply* settled = nullptr);

  DispatcherParts p_;
  bool stopping_ = false;
  // MQTT and Blynk together: a grower's dashboard sends a command now and
  // then; a retained or replayed backlog, or a script gone wrong, is cut off.
  static constexpr double kRemotePerS = 10, kRemoteBurst = 20;
  RateLimit remote_limit_{kRemotePerS, kRemoteBurst};
  // Results the worker posts to the loop check this first: the dispatcher
  // may be gone by the time they run.
  std::shared_ptr<bool> alive_ = std::make_shared<bool>(true);
};

}  // namespace hydro::app
