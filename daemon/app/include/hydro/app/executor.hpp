#pragma once
// Carries out the core's actions. A planned dose is recorded before its PULSE
// leaves, and the core's totals are durable before that, so a crash cannot
// forget a dose. The executor keeps the ledger of pulses in flight, turns
// every action into its history row and event, and feeds the link's answers
// back to the core. It sees the link and the history only through
// link::PulsePort and history::Journal, so its tests use fakes of both
// around a real Controller on a virtual clock.
#include <nlohmann/json.hpp>

#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "hydro/core/controller.hpp"
#include "hydro/history/journal.hpp"
#include "hydro/link/pulse_port.hpp"

namespace hydro::app {

class Executor {
 public:
  using Clock = std::function<core::Now()>;
  // Hands a stored event (with its seq) to MQTT; false when it was not taken.
  using Publish = std::function<bool(const nlohmann::json& event)>;

  Executor(core::Controller& controller, link::PulsePort& link, history::Journal& journal,
           Clock clock);

  // Every action of one core decision, in order. `reading_arrived`: when the
  // reading that led to it came in, to time reading -> PULSE.
  void apply(const core::Actions& actions,
             std::optional<std::chrono::steady_clock::time_point> reading_arrived = {});
  // The firmware's DONE: closes the dose in flight on that pump, then the core.
  void pulse_done(core::Pump pump, int pulse_ms, core::Controller::DoneEnd end);
  // Every dose in flight ends as interrupted (link lost, reboot, failsafe,
  // shutdown): it may have run in full, so it stays counted.
  void interrupt_running(const std::string& why);

  // Stores the event in the history (which gives it seq and time) and hands
  // it to MQTT once publish_from has been called.
  void emit(nlohmann::json event);
  // From now on events go to `publish`, starting with every stored event
  // after `handed_seq` that MQTT never took (those emitted before telemetry
  // existed, and any a kill -9 cut between the history write and paho).
  void publish_from(Publish publish, std::int64_t handed_seq);

  // `done` once the dose's fate is known: the firmware took its PULSE, or it
  // was never sent or refused, or the reply was lost (it may have run, and
  // stays counted). Register before applying the actions that plan it.
  struct Fate {
    enum class Kind { running, refused, unknown } kind;
    std::string detail;  // why, unless running
  };
  using Settled = std::function<void(const Fate&)>;
  void on_settled(std::int64_t dose_id, Settled done);

  // The core's PersistentState, saved whenever its revision moved.
  void save_state_if_changed();

  [[nodiscard]] const std::optional<core::SendPulse>& running(core::Pump pump) const {
    return running_[core::index(pump)];
  }
  [[nodiscard]] std::optional<double> last_reading_to_pulse_ms() const {
    return last_reading_to_pulse_ms_;
  }
  // Called when the firmware refuses a PULSE because it is latched in
  // FAILSAFE (its event may have been missed): the daemon recovers it.
  void on_failsafe_refusal(std::function<void()> fn) { failsafe_refusal_ = std::move(fn); }
  // Called after actions that change the status line (alarms, cycle).
  void on_status_change(std::function<void()> fn) { status_changed_ = std::move(fn); }
  // Sees every event as it is emitted, stored or not (the alerts).
  void on_event(std::function<void(const nlohmann::json&)> fn) { event_seen_ = std::move(fn); }

 private:
  void send_pulse(const core::SendPulse& pulse);
  void recorded(const core::SendPulse& pulse, const std::string& error,
                std::optional<std::chrono::steady_clock::time_point> arrived);
  void refuse(const core::SendPulse& pulse, const std::string& why, core::Controller::Refusal by);
  void settle(std::int64_t dose_id, const Fate& fate);
  void cancel_recording(const std::string& why);
  void pulse_result(const core::SendPulse& pulse, const link::Result<link::PulseReply>& r);
  void dose_finished(const core::SendPulse& pulse, const char* outcome, const std::string& error);
  bool apply_one(const core::Action& action);
  void mark_handed(const nlohmann::json& event);

  core::Controller& controller_;
  link::PulsePort& link_;
  history::Journal& journal_;
  Clock clock_;
  Publish publish_;
  std::optional<std::int64_t> handed_seq_;
  std::optional<std::uint64_t> saved_revision_;
  // The dose each pump is running (PULSE accepted, DONE not yet seen).
  std::array<std::optional<core::SendPulse>, core::kPumpCount> running_{};
  // Doses whose pending record is being written; a STOP or the link's loss
  // meanwhile cancels them (their PULSE must not follow the STOP).
  struct Recording {
    std::int64_t dose_id;
    std::string cancelled;  // why, once cancelled
  };
  std::vector<Recording> recording_;
  std::vector<std::pair<std::int64_t, Settled>> settled_;
  std::function<void()> failsafe_refusal_;
  std::optional<std::int64_t> fill_id_;
  std::optional<std::chrono::steady_clock::time_point> reading_arrived_;
  std::optional<double> last_reading_to_pulse_ms_;
  std::function<void()> status_changed_;
  std::function<void(const nlohmann::json&)> event_seen_;
};

// Keys of the small JSON blobs in the history's state table.
inline constexpr const char* kMqttHandedKey = "mqtt_event_seq";  // last seq MQTT took

nlohmann::json dose_json(const core::SendPulse& pulse);

}  // namespace hydro::app
