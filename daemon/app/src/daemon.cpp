#include "hydro/app/daemon.hpp"

#include <boost/asio/post.hpp>
#include <spdlog/spdlog.h>

#include <cmath>
#include <filesystem>
#include <future>
#include <stdexcept>

#include "alert_service.hpp"
#include "backup_service.hpp"
#include "hydro/common/version.hpp"
#include "clock.hpp"
#include "hydro/common/json_text.hpp"
#include "record.hpp"
#include "reports.hpp"
#include "restore.hpp"

namespace hydro::app {

namespace asio = boost::asio;
using nlohmann::json;
using std::chrono::milliseconds;
using std::chrono::steady_clock;

namespace {

constexpr milliseconds kTickInterval{100};
constexpr milliseconds kShutdownLinkTimeout{3000};
constexpr milliseconds kRetentionInterval{std::chrono::hours(24)};
constexpr const char* kFailsafeAlarm = "firmware_failsafe";
constexpr std::chrono::seconds kFailsafeRetry{5};  // CLEAR again after it failed

milliseconds seconds_ms(double s) { return milliseconds(std::llround(s * 1000.0)); }

}  // namespace

Daemon::Daemon(asio::io_context& io, std::string config_file, Overrides overrides,
               HydrodConfig config)
    : io_(io),
      config_file_(std::move(config_file)),
      overrides_(std::move(overrides)),
      config_(std::move(config)),
      sample_timer_(io),
      tick_timer_(io),
      flush_timer_(io),
      retention_timer_(io),
      stop_timer_(io),
      failsafe_timer_(io),
      lag_timer_(io) {}

Daemon::~Daemon() = default;

void Daemon::start() {
  const auto& dir = config_.app.state_dir;
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw std::runtime_error("state_dir " + dir + ": " + ec.message());

  history_ = std::make_unique<history::Writer>(
      std::make_unique<history::History>(config_.history, dir),
      [this](std::function<void()> f) { asio::post(io_, std::move(f)); },
      [](const char* what, const std::string& error) {
        spdlog::error("history: {}: {}", what, error);
      });
  spdlog::info("history: {}", history_->path());
  const auto n = system_now();
  // Read before the core's first event. Absent (a new database, or one from
  // before this was kept): what is there now counts as handed to MQTT.
  const std::int64_t handed = history_->call([](history::History& h) {
    if (auto saved = h.load_state(kMqttHandedKey); saved && saved->is_number_integer())
      return saved->get<std::int64_t>();
    return h.max_event_seq();
  });

  link_ = std::make_unique<link::Link>(
      io_, config_.serial,
      link::Link::Callbacks{
          [this](const link::HelloInfo& h, const link::StatusInfo& s) { on_link_up(h, s); },
          [this](const std::string& reason) { on_link_down(reason); },
          [this](const link::Event& e) { on_link_event(e); }});
  restore_core(n);
  start_alerts(n);
  start_services();
  if (telemetry_ && config_.telemetry.mqtt.enabled)
    executor_->publish_from([this](const json& e) { return telemetry_->publish_event(e); }, handed);

  link_->start();
  // Periods are read at each run: a reload may change the sampling interval.
  every(sample_timer_, [this] { return seconds_ms(config_.app.sampling.interval_s); },
        [this] { sample(); });
  every(tick_timer_, [] { return kTickInterval; },
        [this] {
          const auto now = system_now();
          executor_->apply(controller_->on_tick(now));
          grower_->apply_profile(now, false);  // at local midnight
          grower_->update_probe_health(now, false);
          if (alerts_) alerts_->tick(controller_->persistent(), now);
        });
  every(flush_timer_, [this] { return seconds_ms(config_.history.flush_interval_s); },
        [this] { history_->flush(); });
  every(retention_timer_, [] { return kRetentionInterval; }, [this] { start_retention(); });
  retention_ = std::make_unique<history::RetentionWorker>(history_->path());
  start_retention();
  watch_lag();
  notify_status();
}

// The core from its saved state, with every dose a crash interrupted counted.
void Daemon::restore_core(const core::Now& n) {
  // Start-up reads wait for the writer (the loop is not running yet).
  auto restored = history_->call([&](history::History& h) { return restore_from(h, n.wall_ms); });
  calibration_ = std::make_unique<CalibrationService>(config_.controller.sensors, *history_);
  calibration_->restore(history_->call(
      [](history::History& h) { return h.load_state(CalibrationService::kStateKey); }));
  controller_ = std::make_unique<core::Controller>(
      calibration_->effective(config_.controller),
      [this](double ph, double tds_ppm) {
        const auto d = (*config_.fis)(ph, tds_ppm);
        return core::FisOutput{d.ph_up_ms,    d.ph_down_ms,    d.ab_mix_ms,
                               d.ph_up_fired, d.ph_down_fired, d.ab_mix_fired};
      },
      std::move(restored.state));
  executor_ = std::make_unique<Executor>(*controller_, *link_, *history_, system_now);
  executor_->on_status_change([this] { notify_status(); });
  executor_->on_failsafe_refusal([this] {
    if (!failsafe_latched_) recover_failsafe("a PULSE was refused as failsafe");
  });
  executor_->apply(controller_->on_start(n, restored.pending));
  grower_ = std::make_unique<Grower>(config_, *controller_, *executor_, *history_, *calibration_);
  grower_->restore();
  grower_->apply_profile(n, true);
  grower_->update_probe_health(n, true);
}

// After the core: its open alarms are the ones alerted before the restart.
void Daemon::start_alerts(const core::Now& n) {
  if (!config_.alerts.enabled()) return;
  alerts_ = std::make_unique<AlertService>(
      config_.alerts, config_.telemetry.mqtt.device_id, config_.app.state_dir,
      [this](std::function<void()> f) { asio::post(io_, std::move(f)); },
      [this](const std::string& channel, const std::string& why) {
        if (stopping_) return;
        executor_->apply(controller_
                             ->set_app_alarm(system_now(), AlertService::channel_alarm(channel),
                                             "alert channel " + channel +
                                                 " rejects its configuration (" + why +
                                                 "): not retried until a reload changes its "
                                                 "settings, or hydrod restarts")
                             .actions);
      },
      [this](const alerts::BlynkEvent& e, int timeout_s) { return blynk_alert(e, timeout_s); },
      AlertService::DigestSources{
          // Yesterday's rows: long written, no flush to wait for.
          [this](history::HistoryQuery q, history::QueryWorker::Done done) {
            return queries_->submit(std::move(q), std::move(done));
          },
          [this] {
            const auto& b = controller_->band();
            return alerts::DigestBand{b.ph_min, b.ph_max, b.tds_min_ppm, b.tds_max_ppm};
          },
          [this] {
            std::vector<alerts::BottleLevel> out;
            const auto st = controller_->status(system_now(), core::Controller::Detail::brief);
            for (std::size_t i = 0; i < st.bottles.size(); ++i)  // by index(Pump)
              if (const auto& b = st.bottles[i]; b.remaining_ml)
                out.push_back({core::to_string(core::kPumps[i]), *b.remaining_ml, b.days_left});
            return out;
          }});
  alerts_->restore(controller_->persistent(), n);
  executor_->on_event([this](const json& e) { alerts_->on_event(e, system_now()); });
  spdlog::info("alerts: {} channel(s)", config_.alerts.channels.size());
}

// On the delivery thread: the Blynk link lives on the loop, so the publish
// is posted there and waited for (the loop never waits on it).
alerts::SendResult Daemon::blynk_alert(const alerts::BlynkEvent& e, int timeout_s) {
  using Outcome = alerts::SendResult::Outcome;
  auto done = std::make_shared<std::promise<alerts::SendResult>>();
  auto result = done->get_future();
  asio::post(io_, [this, done, e] {
    if (stopping_ || !telemetry_) {
      done->set_value({Outcome::retry, stopping_ ? "hydrod is stopping"
                                                 : "Blynk is not running (blynk.enabled takes "
                                                   "effect after a restart)"});
      return;
    }
    const auto why = telemetry_->publish_blynk_event(e.code, e.description);
    done->set_value(why ? alerts::SendResult{Outcome::retry, *why}
                        : alerts::SendResult{Outcome::accepted, "published to Blynk"});
  });
  if (result.wait_for(std::chrono::seconds(timeout_s)) != std::future_status::ready)
    return {Outcome::retry, "hydrod's loop did not take the Blynk event in time"};
  try {
    return result.get();
  } catch (const std::future_error&) {  // the loop stopped with the post undone
    return {Outcome::retry, "hydrod is stopping"};
  }
}

// Queued alerts stay in the outbox; a channel whose settings changed (or
// that is gone) no longer has its rejection alarm: it is tried again.
void Daemon::reload_alerts(const core::Now& n) {
  if (!alerts_) {
    start_alerts(n);  // the first channels: opens the outbox
    return;
  }
  for (const auto& channel : alerts_->reconfigure(config_.alerts))
    executor_->apply(
        controller_->set_app_alarm(n, AlertService::channel_alarm(channel), std::nullopt).actions);
  spdlog::info("alerts: {} channel(s)", config_.alerts.channels.size());
}

void Daemon::start_services() {
  // As many queued history queries as there can be clients.
  queries_ = std::make_unique<history::QueryWorker>(
      history_->path(), static_cast<std::size_t>(config_.app.socket.max_clients));
  backups_ = std::make_unique<BackupService>(
      [this](std::function<void()> f) { asio::post(io_, std::move(f)); },
      backup::Sources{config_.app.state_dir, history_->path(), config_file_,
                      overrides_.instance.value_or(""), version::text()},
      config_.app.state_dir + "/.backup");
  dispatcher_ = std::make_unique<Dispatcher>(DispatcherParts{
      io_, config_, config_file_, *controller_, *executor_, *calibration_, *grower_, *history_,
      *queries_,
      system_now, [this] { return state_json(); },
      [this] { return link_->up(); }, [this] { return reload(); },
      [this] { return alerts_.get(); }, *backups_});
  server_ = std::make_unique<ControlServer>(
      io_, config_.app.socket,
      [this](const json& r, ControlServer::Reply reply, ControlServer::Passed passed) {
        dispatcher_->handle_async(r, std::move(reply), std::move(passed));
      });
  server_->start();
  spdlog::info("control socket: {}", config_.app.socket.path);

  if (config_.telemetry.mqtt.enabled || config_.telemetry.blynk.enabled) {
    telemetry_ = std::make_unique<telemetry::Telemetry>(
        io_, config_.telemetry, config_.app.state_dir, [this](const json& r) {
          const auto& mqtt = config_.telemetry.mqtt;
          return handle(r, Origin{true, mqtt.max_dose_ms, mqtt.max_dose_ml});
        });
    telemetry_->start();
  }
}

// Off the loop, on its own connection (history::RetentionWorker).
void Daemon::start_retention() {
  retention_->start(config_.history, system_now().wall_ms, log_retention);
}

void Daemon::watch_lag() {
  lag_timer_.expires_after(LoopLag::kPeriod);
  const auto due = lag_timer_.expiry();
  lag_timer_.async_wait([this, due](const boost::system::error_code& ec) {
    if (ec || stopping_) return;
    loop_lag_.record(std::chrono::duration<double, std::milli>(steady_clock::now() - due).count());
    watch_lag();
  });
}

void Daemon::every(asio::steady_timer& timer, std::function<milliseconds()> period,
                   std::function<void()> job) {
  timer.expires_after(period());
  timer.async_wait([this, &timer, period = std::move(period),
                    job = std::move(job)](const boost::system::error_code& ec) mutable {
    if (ec || stopping_) return;
    job();
    every(timer, std::move(period), std::move(job));
  });
}

// ---- the link ----

void Daemon::sample() {
  if (!link_->up() || read_in_flight_) return;
  read_in_flight_ = true;
  link_->read(config_.app.sampling.read_samples, [this](link::Result<link::ReadResult> r) {
    read_in_flight_ = false;
    if (stopping_) return;
    if (!r) {
      spdlog::debug("READ failed: {}", r.error().message);
      return;
    }
    const auto arrived = steady_clock::now();
    const auto& v = r.value();
    calibration_->add_raw(v.ph_raw, v.tds_raw);
    executor_->apply(controller_->on_sample(system_now(), raw_sample(v)), arrived);
    const auto n = system_now();
    const auto row = reading_row(controller_->status(n, core::Controller::Detail::brief), v, n.wall_ms);
    history_->add_reading(row);
    if (telemetry_) telemetry_->publish_state(state_json());
  });
}

void Daemon::on_link_up(const link::HelloInfo& hello, const link::StatusInfo& status) {
  spdlog::info("link up: {} on {} (reset cause {})", hello.fw, json_text::dump(link_->health()["device"]),
               hello.reset_cause);
  failsafe_latched_ = false;
  failsafe_timer_.cancel();
  if (status.failsafe) {
    recover_failsafe("latched when the link came up");
    return;
  }
  const auto n = system_now();
  executor_->apply(controller_->set_app_alarm(n, kFailsafeAlarm, std::nullopt).actions);
  executor_->apply(controller_->on_link(n, true));
  notify_status();
}

void Daemon::on_link_down(const std::string& reason) {
  spdlog::warn("link down: {}", reason);
  failsafe_latched_ = false;  // a new link's STATUS tells afresh
  failsafe_timer_.cancel();
  executor_->interrupt_running("link lost before the pulse finished: " + reason);
  executor_->apply(controller_->on_link(system_now(), false));
  notify_status();
}

void Daemon::on_link_event(const link::Event& event) {
  if (const auto* done = std::get_if<link::DoneEvent>(&event)) {
    executor_->pulse_done(core::pump(done->channel), done->pulse_ms, done->end);
  } else if (const auto* boot = std::get_if<link::BootEvent>(&event)) {
    spdlog::warn("firmware rebooted (reset cause {})", boot->reset_cause);
    executor_->interrupt_running("the firmware rebooted (" + boot->reset_cause + ")");
  } else if (const auto* fs = std::get_if<link::FailsafeEvent>(&event)) {
    spdlog::error("firmware entered FAILSAFE: {}", fs->reason);
    executor_->interrupt_running("firmware failsafe: " + fs->reason);
    recover_failsafe("entered while the link was up (" + fs->reason +
                     "): hydrod was silent past the firmware's host timeout");
  }
}

// The latch means the firmware turned every relay off because it heard
// nothing from hydrod for the host timeout: the loop stalled (SIGSTOP, a
// blocked disk) while the link stayed up. That is over once this runs, the
// doses it cut are counted as interrupted, and the cycle measures afresh
// before it doses again, so clearing it is safe. Until CLEAR is confirmed
// the core sees the link as down, so no dose is planned or answered ok;
// if CLEAR fails, alarm firmware_failsafe says so, and it is tried again.
void Daemon::recover_failsafe(const std::string& why) {
  failsafe_latched_ = true;
  executor_->apply(controller_->on_link(system_now(), false));
  notify_status();
  spdlog::warn("firmware FAILSAFE {}; sending CLEAR", why);
  link_->clear([this, why](link::Result<link::Done> r) {
    if (stopping_ || !failsafe_latched_) return;
    const auto n = system_now();
    if (!r) {
      const auto msg = "the firmware is latched in FAILSAFE (" + why + ") and CLEAR failed: " +
                       r.error().message + "; no dosing until it is cleared";
      spdlog::error("{}", msg);
      executor_->apply(controller_->set_app_alarm(n, kFailsafeAlarm, msg).actions);
      failsafe_timer_.expires_after(kFailsafeRetry);
      failsafe_timer_.async_wait([this, why](const boost::system::error_code& ec) {
        if (!ec && failsafe_latched_ && link_->up()) recover_failsafe(why);
      });
      return;
    }
    spdlog::warn("FAILSAFE cleared; dosing resumes after a fresh reading");
    failsafe_latched_ = false;
    executor_->apply(controller_->set_app_alarm(n, kFailsafeAlarm, std::nullopt).actions);
    executor_->apply(controller_->on_link(n, true));
    notify_status();
  });
}

// ---- status ----

json Daemon::state_json() {
  const auto n = system_now();
  json link = link_ ? link_->health() : json::object();
  const auto latency = executor_->last_reading_to_pulse_ms();
  link["last_reading_to_pulse_ms"] = latency ? json(*latency) : json();
  auto s = app::state_json(controller_->status(n), n.wall_ms, std::move(link),
                           telemetry_ ? telemetry_->health() : json());
  s["profile"] = grower_->profile_json(n);
  s["probe_health"] = grower_->probe_health_json(n);
  s["loop"] = loop_lag_.to_json();
  if (alerts_) s["alerts"] = alerts_->status_json();
  return s;
}

std::string Daemon::status_line() {
  return app::status_line(controller_->status(system_now(), core::Controller::Detail::brief),
                          link_ && link_->up());
}

void Daemon::notify_status() {
  auto line = status_line();
  if (line == last_status_line_) return;
  last_status_line_ = line;
  if (status_listener_) status_listener_(line);
}

// ---- commands, reload and shutdown ----

json Daemon::handle(const json& request, const Origin& origin) {
  return dispatcher_->handle(request, origin);
}

std::vector<std::string> Daemon::reload() {
  auto r = prepare_reload(config_file_, overrides_, config_);
  if (!r.config) {
    for (const auto& e : r.errors) spdlog::error("reload: {}", e);
    spdlog::error("reload: {} is invalid; keeping the running configuration", config_file_);
    return r.errors;
  }
  // Bound to open resources: say so rather than half-apply.
  for (const auto& key : r.restart_only)
    spdlog::warn("reload: changes to \"{}\" take effect after a restart", key);
  const bool alerts_changed = !(config_.alerts == r.config->alerts);
  take_reloadable(config_, *r.config);
  spdlog::set_level(spdlog::level::from_str(config_.app.log.level));
  const auto n = system_now();
  if (alerts_changed) reload_alerts(n);
  executor_->apply(controller_->reconfigure(n, calibration_->effective(config_.controller)));
  grower_->apply_profile(n, true);
  grower_->update_probe_health(n, true);
  spdlog::info("reload: {} applied", config_file_);
  return {};
}

void Daemon::shutdown(std::function<void()> done) {
  if (stopping_) return;
  stopping_ = true;
  spdlog::info("shutting down: STOP to the firmware, flushing history");
  for (auto* t : {&sample_timer_, &tick_timer_, &flush_timer_, &retention_timer_,
                  &failsafe_timer_, &lag_timer_})
    t->cancel();
  if (dispatcher_) dispatcher_->stop();
  if (server_) server_->stop();
  auto finished = std::make_shared<bool>(false);
  auto finish = [this, done = std::move(done), finished] {
    if (*finished) return;
    *finished = true;
    stop_timer_.cancel();
    executor_->interrupt_running("daemon stopped");
    executor_->save_state_if_changed();
    history_->flush();
    if (telemetry_) telemetry_->stop();
    done();
  };
  // A dead port must not hold the exit hostage: the firmware's own host
  // timeout turns every relay off anyway.
  stop_timer_.expires_after(kShutdownLinkTimeout);
  stop_timer_.async_wait([finish](const boost::system::error_code& ec) {
    if (!ec) {
      spdlog::warn("link did not confirm STOP in time; exiting anyway");
      finish();
    }
  });
  link_->stop(finish);
}

}  // namespace hydro::app
