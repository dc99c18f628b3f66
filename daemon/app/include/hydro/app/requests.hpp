#pragma once
// Operator requests (docs/socket.md; remotely docs/mqtt.md) parsed into typed
// commands, as the one command table (hydro/common/operator_commands.hpp)
// says. Pure: this decides whether a request is well-formed, naming the
// offending field; whether the controller accepts it (caps, lockouts) is
// decided later by the core's operator commands.
#include <nlohmann/json.hpp>

#include <cstdint>
#include <optional>
#include <string>
#include <variant>

#include "hydro/common/limits.hpp"
#include "hydro/common/operator_commands.hpp"
#include "hydro/core/controller.hpp"
#include "hydro/history/history.hpp"

namespace hydro::app {

struct StatusCmd {};
struct PauseCmd {};
struct ResumeCmd {};
struct AlarmsCmd {};
struct ReloadCmd {};
struct HistoryCmd {
  history::HistoryQuery query;
};
struct DoseCmd {
  core::Pump pump = core::Pump::ph_up;
  std::optional<int> pulse_ms;     // exactly one of pulse_ms and volume_ml
  std::optional<double> volume_ml;
};
struct AckCmd {
  std::int64_t alarm_id = 0;
};
struct SetBandCmd {
  core::Controller::BandChange change;
};
enum class CalSensor : std::uint8_t { ph, tds };
enum class CalAction : std::uint8_t { point, show, save, clear };
struct CalibrateCmd {
  CalSensor sensor = CalSensor::ph;
  CalAction action = CalAction::show;
  double value = 0;  // the reference solution (pH, or ppm): `point` only
};
// Forget the learned response (adaptive dosing): one pump (a new bottle) or
// all of them (the tank was refilled).
enum class TuneResetReason : std::uint8_t { operator_request, refill, bottle_swap };
struct TuneResetCmd {
  std::optional<core::Pump> pump;  // nullopt: every dosing pump
  TuneResetReason reason = TuneResetReason::operator_request;
};
// Crop profiles (docs/profiles.md): `stage` is the table's row, set for
// show (the crop's rows are shown) and set.
enum class ProfileAction : std::uint8_t { list, show, set, clear };
struct ProfileCmd {
  ProfileAction action = ProfileAction::list;
  const crops::Stage* stage = nullptr;
};
// Alerts (docs/alerts.md): the listing, and a test through every channel or
// one (its name as the config has it; whether it exists the service says).
struct AlertsCmd {};
struct AlertsTestCmd {
  std::optional<std::string> channel;
};

// The dosing bottles (docs/control.md, "Know the bottles").
enum class BottleAction : std::uint8_t { list, set, refill };
struct BottleCmd {
  BottleAction action = BottleAction::list;
  core::Pump pump = core::Pump::ph_up;  // set and refill
  double size_ml = 0;                   // set
};
// A backup archive (docs/history.md, "Backup and restore"), written into
// the file the socket client passed with the request.
struct BackupCmd {};
using Command = std::variant<StatusCmd, HistoryCmd, DoseCmd, PauseCmd, ResumeCmd, AlarmsCmd,
                             AckCmd, SetBandCmd, CalibrateCmd, ReloadCmd, TuneResetCmd, ProfileCmd,
                             AlertsCmd, AlertsTestCmd, BottleCmd, BackupCmd>;

struct ParsedRequest {
  nlohmann::json id;               // echoed in the reply (null when absent)
  std::optional<Command> command;  // set when the request is well-formed
  std::string error_code;          // bad_request | unknown_command otherwise
  std::string error_message;
};

// Where a request came from. A remote one (MQTT, Blynk) may only be a
// command the table marks remote, never runs the water pump, and its dose
// is held to the config's mqtt.max_dose_ms / max_dose_ml.
struct Origin {
  bool remote = false;
  int max_dose_ms = limits::kMaxManualDoseMs;
  double max_dose_ml = 1e6;
};

// now_ms: the wall clock, for history's default range.
ParsedRequest parse_request(const nlohmann::json& request, std::int64_t now_ms,
                            const Origin& origin = {});

}  // namespace hydro::app
