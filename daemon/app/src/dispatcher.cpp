#include "hydro/app/dispatcher.hpp"

#include <fcntl.h>
#include <sys/stat.h>

#include <boost/asio/post.hpp>

#include <fmt/format.h>

#include "alert_service.hpp"
#include "backup_service.hpp"
#include "hydro/common/json_text.hpp"
#include "hydro/common/reply.hpp"
#include "record.hpp"

namespace hydro::app {

namespace asio = boost::asio;
using nlohmann::json;

namespace {
constexpr const char* kNoAlerts =
    "no alert channels are configured (alerts.channels, docs/alerts.md)";
}  // namespace

json Dispatcher::handle(const json& request, const Origin& origin) {
  const auto n = p_.clock();
  auto parsed = parse_request(request, n.wall_ms, origin);
  if (origin.remote && parsed.command && !remote_limit_.allow(n.mono_ms))
    return error_reply(parsed.id, "refused",
                       fmt::format("too many remote commands: at most {:g} a second (bursts of "
                                   "{:g}); this one was not run",
                                   remote_limit_.per_s(), remote_limit_.burst()));
  return dispatch(parsed);
}

json Dispatcher::dispatch(const ParsedRequest& parsed) {
  if (!parsed.command) return error_reply(parsed.id, parsed.error_code, parsed.error_message);
  if (stopping_) return error_reply(parsed.id, "refused", "hydrod is shutting down");
  return execute(parsed.id, *parsed.command);
}

void Dispatcher::handle_async(const json& request, ControlServer::Reply reply,
                              ControlServer::Passed passed) {
  const auto parsed = parse_request(request, p_.clock().wall_ms);
  if (!stopping_ && parsed.command && std::holds_alternative<BackupCmd>(*parsed.command)) {
    backup(parsed.id, std::move(passed), std::move(reply));
    return;
  }
  const auto* history = parsed.command ? std::get_if<HistoryCmd>(&*parsed.command) : nullptr;
  const auto* dose = parsed.command ? std::get_if<DoseCmd>(&*parsed.command) : nullptr;
  const auto* test = parsed.command ? std::get_if<AlertsTestCmd>(&*parsed.command) : nullptr;
  if (stopping_ || (history == nullptr && dose == nullptr && test == nullptr)) {
    reply(dispatch(parsed));
  } else if (history != nullptr) {
    query(parsed.id, *history, std::move(reply));
  } else if (dose != nullptr) {
    if (auto refused = this->dose(parsed.id, *dose, &reply); !refused.is_null())
      reply(std::move(refused));
  } else if (auto refused = alerts_test(parsed.id, *test, &reply); !refused.is_null()) {
    reply(std::move(refused));  // refused before it took the reply
  }
}

void Dispatcher::query(const json& id, const HistoryCmd& cmd, ControlServer::Reply reply) {
  // The worker reads on its own connection: buffered readings must be in
  // the file first, so the query is submitted once the writer has them.
  p_.history.flush();
  p_.history.after_queued([this, alive = std::weak_ptr<bool>(alive_), id, cmd,
                           reply = std::move(reply)]() mutable {
    if (!alive.expired()) submit_query(id, cmd, std::move(reply));
  });
}

void Dispatcher::submit_query(const json& id, const HistoryCmd& cmd, ControlServer::Reply reply) {
  auto& io = p_.io;
  const bool queued = p_.queries.submit(
      cmd.query, [&io, alive = std::weak_ptr<bool>(alive_), id,
                  reply](json result, std::string error) mutable {
        // Serialised here, on the worker: a 5000-row page is ~1.5 MB of JSON.
        std::string line = json_text::dump(error.empty() ? ok_reply(id, std::move(result))
                                                         : error_reply(id, "internal", error));
        asio::post(io, [alive, reply = std::move(reply), line = std::move(line)]() mutable {
          if (alive.expired()) return;
          reply(ControlServer::Answer::line(std::move(line)));
        });
      });
  if (!queued)
    reply(error_reply(id, "refused",
                      std::to_string(p_.queries.max_queued()) +
                          " history queries are already waiting; try again shortly"));
}

json Dispatcher::command_result(const json& id, core::Controller::CommandResult r, json result) {
  if (!r.ok) return error_reply(id, "refused", r.error);
  p_.executor.apply(r.actions);
  return ok_reply(id, std::move(result));
}

json Dispatcher::execute(const json& id, const Command& command) {
  const auto n = p_.clock();
  return std::visit(
      [&](const auto& cmd) -> json {
        using T = std::decay_t<decltype(cmd)>;
        if constexpr (std::is_same_v<T, StatusCmd>) {
          return ok_reply(id, p_.state());
        } else if constexpr (std::is_same_v<T, HistoryCmd>) {
          // Only the control socket serves history (handle_async, off the
          // loop); remote commands never include it.
          return error_reply(id, "refused", "history is served on the control socket only");
        } else if constexpr (std::is_same_v<T, DoseCmd>) {
          return dose(id, cmd);
        } else if constexpr (std::is_same_v<T, PauseCmd>) {
          return command_result(id, p_.controller.pause(n), {{"paused", true}});
        } else if constexpr (std::is_same_v<T, ResumeCmd>) {
          return command_result(id, p_.controller.resume(n), {{"paused", false}});
        } else if constexpr (std::is_same_v<T, AlarmsCmd>) {
          return ok_reply(id, {{"alarms", p_.state()["alarms"]}});
        } else if constexpr (std::is_same_v<T, AckCmd>) {
          return ack(id, cmd);
        } else if constexpr (std::is_same_v<T, SetBandCmd>) {
          return set_band(id, cmd);
        } else if constexpr (std::is_same_v<T, CalibrateCmd>) {
          return calibrate(id, cmd);
        } else if constexpr (std::is_same_v<T, ProfileCmd>) {
          return p_.grower.profile_command(id, cmd, n);
        } else if constexpr (std::is_same_v<T, TuneResetCmd>) {
          return tune_reset(id, cmd);
        } else if constexpr (std::is_same_v<T, AlertsCmd>) {
          auto* alerts = p_.alerts();
          if (alerts == nullptr) return error_reply(id, "refused", kNoAlerts);
          return ok_reply(id, alerts->listing_json());
        } else if constexpr (std::is_same_v<T, AlertsTestCmd>) {
          return alerts_test(id, cmd);
        } else if constexpr (std::is_same_v<T, BottleCmd>) {
          return bottle(id, cmd);
        } else if constexpr (std::is_same_v<T, BackupCmd>) {
          // Only from the socket, with the file (handle_async); never remote.
          return error_reply(id, "refused", "backup is served on the control socket only");
        } else {
          static_assert(std::is_same_v<T, ReloadCmd>);
          return reload(id);
        }
      },
      command);
}

json Dispatcher::dose(const json& id, const DoseCmd& cmd, ControlServer::Reply* settled) {
  const auto n = p_.clock();
  if (auto why = p_.history.failing())
    return error_reply(id, "refused",
                       "the history cannot be written (" + *why +
                           "); no dose is sent without its record");
  auto r = cmd.pulse_ms ? p_.controller.manual_dose(n, cmd.pump, *cmd.pulse_ms)
                        : p_.controller.manual_dose_ml(n, cmd.pump, *cmd.volume_ml);
  json result = {{"pump", core::to_string(cmd.pump)}, {"queued", true}};
  std::optional<std::int64_t> dose_id;
  for (const auto& a : r.actions) {
    if (const auto* p = std::get_if<core::SendPulse>(&a)) {
      result = dose_json(*p);
      result.erase("reason");
      dose_id = p->dose_id;
    }
  }
  if (!r.ok || settled == nullptr || !dose_id) return command_result(id, std::move(r), result);
  // A dose that will not run is never answered ok: the reply waits for the
  // firmware's answer to its PULSE (or the reason it was never sent).
  p_.executor.on_settled(*dose_id, [alive = std::weak_ptr<bool>(alive_), id, result,
                                    reply = std::move(*settled)](const Executor::Fate& f) mutable {
    if (alive.expired()) return;
    using Kind = Executor::Fate::Kind;
    if (f.kind == Kind::refused) {
      reply(error_reply(id, "refused", "the dose was not pumped: " + f.detail));
      return;
    }
    // Lost after the PULSE left: it may have run, so it is counted as dosed.
    if (f.kind == Kind::unknown) result["outcome_unknown"] = f.detail;
    reply(ok_reply(id, std::move(result)));
  });
  p_.executor.apply(r.actions);
  return nullptr;
}

json Dispatcher::ack(const json& id, const AckCmd& cmd) {
  const auto n = p_.clock();
  auto r = p_.controller.ack_alarm(n, cmd.alarm_id);
  if (r.ok) p_.history.alarm_acked(cmd.alarm_id, n.wall_ms, "operator");
  return command_result(id, std::move(r), {{"alarm_id", cmd.alarm_id}, {"acked", true}});
}

json Dispatcher::set_band(const json& id, const SetBandCmd& cmd) {
  const auto n = p_.clock();
  auto r = p_.controller.set_band(n, cmd.change);
  const auto band = p_.controller.band();
  return command_result(id, std::move(r),
                        {{"ph_min", band.ph_min},
                         {"ph_max", band.ph_max},
                         {"tds_min_ppm", band.tds_min_ppm},
                         {"tds_max_ppm", band.tds_max_ppm}});
}

json Dispatcher::calibrate(const json& id, const CalibrateCmd& cmd) {
  const auto n = p_.clock();
  // A temperature counts as measured only when the sensor is in use.
  const auto st = p_.controller.status(n, core::Controller::Detail::brief);
  const bool measured = st.temperature_c && st.sensors[core::index(core::Sensor::temperature)].used;
  const CalibrationMoment moment{p_.link_up(), st.temperature_c, measured, n.wall_ms};
  auto answer = p_.calibration.handle(id, cmd, moment);
  if (answer.saved) {
    p_.executor.apply(p_.controller.reconfigure(n, p_.calibration.effective(p_.config.controller)));
    p_.grower.update_probe_health(n, true);
  }
  return std::move(answer.reply);
}

json Dispatcher::tune_reset(const json& id, const TuneResetCmd& cmd) {
  const char* why = cmd.reason == TuneResetReason::refill        ? "tank refilled"
                    : cmd.reason == TuneResetReason::bottle_swap ? "bottle swapped"
                                                                 : "operator request";
  json pumps = json::array();
  for (core::Pump p : {core::Pump::ph_up, core::Pump::ph_down, core::Pump::ab_mix})
    if (!cmd.pump || *cmd.pump == p) pumps.push_back(core::to_string(p));
  const bool refill = cmd.reason == TuneResetReason::refill;
  return command_result(id, p_.controller.reset_response(p_.clock(), cmd.pump, why, refill),
                        {{"reset", pumps}, {"reason", why}});
}

json Dispatcher::bottle(const json& id, const BottleCmd& cmd) {
  if (cmd.action == BottleAction::list) return ok_reply(id, {{"bottles", p_.state()["bottles"]}});
  const auto n = p_.clock();
  auto r = p_.controller.set_bottle(
      n, cmd.pump, cmd.action == BottleAction::set ? std::optional(cmd.size_ml) : std::nullopt);
  json result = nullptr;
  if (r.ok)
    result = {{"pump", core::to_string(cmd.pump)},
              {"bottle", p_.state()["bottles"][core::to_string(cmd.pump)]}};
  return command_result(id, std::move(r), std::move(result));
}

json Dispatcher::reload(const json& id) {
  const auto errors = p_.reload();
  if (errors.empty()) return ok_reply(id, {{"reloaded", true}});
  auto reply = error_reply(id, "refused",
                           p_.config_file + " is invalid (" + std::to_string(errors.size()) +
                               " errors); the running configuration is kept");
  reply["error"]["details"] = errors;
  return reply;
}

void Dispatcher::backup(const json& id, ControlServer::Passed file, ControlServer::Reply reply) {
  if (!file) {
    reply(error_reply(id, "refused",
                      "backup writes into a file passed with the request (SCM_RIGHTS): use "
                      "`hydroctl backup FILE`"));
    return;
  }
  // A pipe or socket nobody reads would hold the backup thread, and with
  // it hydrod's exit, for ever: only a regular file, opened for writing.
  struct stat st {};
  const int mode = ::fcntl(file->get(), F_GETFL);
  if (::fstat(file->get(), &st) != 0 || !S_ISREG(st.st_mode) || mode < 0 ||
      (mode & O_ACCMODE) == O_RDONLY) {
    reply(error_reply(id, "refused",
                      "the file passed for the backup is not a regular file open for writing"));
    return;
  }
  if (p_.backups.running()) {
    reply(
        error_reply(id, "refused", "a backup is already being written; try again when it is done"));
    return;
  }
  // The snapshot is read on another connection: buffered readings go into
  // the file first, as for a history query.
  p_.history.flush();
  p_.history.after_queued([this, alive = std::weak_ptr<bool>(alive_), id, file = std::move(file),
                           reply = std::move(reply)]() mutable {
    if (alive.expired()) return;
    const bool started =
        p_.backups.start(std::move(file), p_.clock().wall_ms,
                         [alive, id, reply](json result, std::string error) mutable {
                           if (alive.expired()) return;
                           reply(error.empty() ? ok_reply(id, std::move(result))
                                               : error_reply(id, "internal", error));
                         });
    if (!started)
      reply(error_reply(id, "refused",
                        "a backup is already being written; try again when it is done"));
  });
}

json Dispatcher::alerts_test(const json& id, const AlertsTestCmd& cmd,
                             ControlServer::Reply* settled) {
  auto* alerts = p_.alerts();
  if (alerts == nullptr) return error_reply(id, "refused", kNoAlerts);
  std::shared_ptr<ControlServer::Reply> reply;
  AlertService::TestDone done;
  if (settled != nullptr) {
    reply = std::make_shared<ControlServer::Reply>(std::move(*settled));
    done = [alive = std::weak_ptr<bool>(alive_), id, reply](const json& result) {
      if (!alive.expired()) (*reply)(ok_reply(id, result));
    };
  }
  const auto start = alerts->test(cmd.channel, std::move(done));
  if (!start.refused.empty()) {
    auto refused = error_reply(id, "refused", start.refused);
    if (!reply) return refused;
    (*reply)(std::move(refused));  // it holds the reply now
    return nullptr;
  }
  if (reply) return nullptr;
  // The outcome is in the log and in the `alerts` listing's last_test.
  return ok_reply(id, {{"started", true}, {"channels", start.channels}});
}

}  // namespace hydro::app
