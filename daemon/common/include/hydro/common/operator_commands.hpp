#pragma once
// The operator commands of hydrod, defined once: the control socket, MQTT,
// Blynk and hydroctl all take their names, fields, types, units and ranges
// from this table. daemon/app parses a request into its typed command by
// walking the row (requests.cpp), refusing a command that may not come
// remotely; hydroctl builds requests and prints help from it and leaves the
// ranges to the daemon, which refuses and says why. docs/socket.md and
// docs/mqtt.md are kept in step with it by tests/app/command_table_test.cpp.
//
// Adding a command: one row here, one builder in app/src/requests.cpp, one
// branch in the dispatcher.
#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <string_view>

#include "hydro/common/crops.hpp"
#include "hydro/common/limits.hpp"

namespace hydro::ops {

enum class Type : std::uint8_t {
  integer,
  number,
  pump,         // any pump locally; remotely a dosing pump (the level
                // controller alone runs the water pump from afar)
  dosing_pump,  // ph_up, ph_down, ab_mix
  choice,       // one of `choices`, in the order of the command's enum
  history,      // validated by history::parse_history_query (its own ranges)
  name,         // a name from the config (an alert channel's): `min`..`max`
                // letters, digits, _ or -
};

// A remote command may be held to a lower limit than the table's, set in
// the config (mqtt.max_dose_ms, mqtt.max_dose_ml).
enum class RemoteLimit : std::uint8_t { none, dose_ms, dose_ml };

struct Field {
  std::string_view name;
  Type type;
  std::string_view unit;  // "ms", "mL", "pH", "ppm", "mS/cm", "s", or empty
  double min = 0, max = 0;  // inclusive; integer and number only
  bool required = false;
  std::span<const std::string_view> choices = {};
  RemoteLimit remote_limit = RemoteLimit::none;
  std::string_view doc = {};
};

struct Command {
  std::string_view name;
  std::span<const Field> fields;
  bool remote;  // may come over MQTT and Blynk
  std::string_view doc;
};

namespace detail {
inline constexpr double kMaxId = 9'007'199'254'740'992.0;  // 2^53: exact in every JSON reader
inline constexpr std::array<std::string_view, 2> kSensors{"ph", "tds"};
inline constexpr std::array<std::string_view, 4> kCalActions{"point", "show", "save", "clear"};
inline constexpr std::array<std::string_view, 3> kTuneReasons{"operator", "refill", "bottle_swap"};

inline constexpr std::array<Field, 6> kHistory{{
    {"since_s", Type::history, "s", 0, 0, false, {}, RemoteLimit::none, "start, Unix seconds (default: 24 h before until_s)"},
    {"until_s", Type::history, "s", 0, 0, false, {}, RemoteLimit::none, "end, Unix seconds (default: now)"},
    {"kinds", Type::history, "", 0, 0, false, {}, RemoteLimit::none, "array of readings, doses, cycles, alarms, fills, events (default: all)"},
    {"limit", Type::history, "", 0, 0, false, {}, RemoteLimit::none, "rows per kind, the newest"},
    {"offset", Type::history, "", 0, 0, false, {}, RemoteLimit::none, "rows per kind to skip (paging: the reply's next)"},
    {"bucket_s", Type::history, "s", 0, 0, false, {}, RemoteLimit::none, "average readings over buckets of this many seconds"},
}};
inline constexpr std::array<Field, 3> kDose{{
    {"pump", Type::pump, "", 0, 0, true, {}, RemoteLimit::none, "the pump to run"},
    {"ms", Type::integer, "ms", 1, limits::kMaxManualDoseMs, false, {}, RemoteLimit::dose_ms,
     "pulse length; exactly one of ms and ml"},
    {"ml", Type::number, "mL", 0.001, 1e6, false, {}, RemoteLimit::dose_ml,
     "volume, at the pump's calibrated ml_per_s"},
}};
inline constexpr std::array<Field, 1> kAck{{
    {"alarm_id", Type::integer, "", 1, kMaxId, true, {}, RemoteLimit::none, "the alarm's id (status.alarms)"},
}};
inline constexpr std::array<Field, 6> kSetBand{{
    {"ph_min", Type::number, "pH", limits::kBandPhMin, limits::kBandPhMax, false, {}, RemoteLimit::none, "lower pH bound"},
    {"ph_max", Type::number, "pH", limits::kBandPhMin, limits::kBandPhMax, false, {}, RemoteLimit::none, "upper pH bound"},
    {"tds_min_ppm", Type::number, "ppm", 0, limits::kBandTdsMaxPpm, false, {}, RemoteLimit::none, "lower TDS bound"},
    {"tds_max_ppm", Type::number, "ppm", 0, limits::kBandTdsMaxPpm, false, {}, RemoteLimit::none, "upper TDS bound"},
    {"ec_min_ms_cm", Type::number, "mS/cm", 0, limits::kBandEcMaxMsCm, false, {}, RemoteLimit::none,
     "lower TDS bound as EC, at sensors.tds.ec_scale (instead of tds_min_ppm)"},
    {"ec_max_ms_cm", Type::number, "mS/cm", 0, limits::kBandEcMaxMsCm, false, {}, RemoteLimit::none,
     "upper TDS bound as EC (instead of tds_max_ppm)"},
}};
inline constexpr std::array<Field, 3> kCalibrate{{
    {"sensor", Type::choice, "", 0, 0, true, kSensors, RemoteLimit::none, "which probe"},
    {"action", Type::choice, "", 0, 0, true, kCalActions, RemoteLimit::none, "what to do"},
    {"value", Type::number, "pH or ppm", 0, limits::kCalTdsMaxPpm, false, {}, RemoteLimit::none,
     "the reference solution, action point only: pH 0..14, or TDS 1..5000 ppm"},
}};
inline constexpr std::array<Field, 2> kTuneReset{{
    {"pump", Type::dosing_pump, "", 0, 0, false, {}, RemoteLimit::none, "one pump (default: every dosing pump)"},
    {"reason", Type::choice, "", 0, 0, false, kTuneReasons, RemoteLimit::none, "why: refill resets every pump, bottle_swap needs pump"},
}};
inline constexpr std::array<std::string_view, 4> kProfileActions{"list", "show", "set", "clear"};
inline constexpr std::array<Field, 3> kProfile{{
    {"action", Type::choice, "", 0, 0, true, kProfileActions, RemoteLimit::none,
     "list the profiles, show one, set one (until cleared), clear (back to the config's schedule)"},
    {"name", Type::choice, "", 0, 0, false, crops::kCropNames, RemoteLimit::none,
     "the crop (hydro/common/crops.hpp); show and set only"},
    {"stage", Type::choice, "", 0, 0, false, crops::kStageNames, RemoteLimit::none,
     "its growth stage (default: its first); set only"},
}};
inline constexpr std::array<Field, 1> kAlertsTest{{
    {"channel", Type::name, "", 1, 32, false, {}, RemoteLimit::none,
     "one channel's name (status.alerts.channels; default: every channel)"},
}};
inline constexpr std::array<std::string_view, 3> kBottleActions{"list", "set", "refill"};
inline constexpr std::array<Field, 3> kBottle{{
    {"action", Type::choice, "", 0, 0, true, kBottleActions, RemoteLimit::none,
     "list the bottles, set a bottle's size (it is full), refill it to the last size set"},
    {"pump", Type::dosing_pump, "", 0, 0, false, {}, RemoteLimit::none, "the bottle's pump; set and refill only"},
    {"ml", Type::number, "mL", 1, limits::kMaxBottleMl, false, {}, RemoteLimit::none,
     "the bottle's size, full; set only"},
}};
}  // namespace detail

inline constexpr std::array<Command, 16> kCommands{{
    {"status", {}, false, "the whole state: readings, pumps, cycle, band, sensors, alarms"},
    {"history", detail::kHistory, false, "recorded readings, doses, cycles, alarms, fills and events"},
    {"dose", detail::kDose, true, "a manual dose, through the same caps and lockouts as automatic ones"},
    {"pause", {}, true, "stop automatic dosing and filling (measuring and alarms go on)"},
    {"resume", {}, true, "resume automatic dosing"},
    {"alarms", {}, false, "the open alarms"},
    {"ack", detail::kAck, true, "acknowledge an alarm (lifts its lockout once the cause is gone)"},
    {"set_band", detail::kSetBand, true, "set the target band until restart or reload (at least one bound)"},
    {"calibrate", detail::kCalibrate, false, "a calibration session: point, show, save, clear"},
    {"reload", {}, false, "read the config file again (as SIGHUP)"},
    {"tune_reset", detail::kTuneReset, false, "forget what adaptive dosing learned (new bottle, refilled tank)"},
    {"profile", detail::kProfile, true, "crop profiles: list, show, set (the band follows it), clear"},
    {"alerts", {}, false, "the alert channels, the alerts sent and those queued in the outbox"},
    {"alerts_test", detail::kAlertsTest, true,
     "send a test notification through every alert channel, or one, and report each result"},
    {"bottle", detail::kBottle, true, "the dosing bottles: list (remaining mL, days left, use per day), set a size, refill"},
    {"backup", {}, false,
     "write a backup archive (history, saved state, config, MQTT and alert outboxes) into the file "
     "passed with the request"},
}};

inline constexpr const Command* find(std::string_view name) {
  for (const auto& c : kCommands)
    if (c.name == name) return &c;
  return nullptr;
}
inline constexpr const Field* find_field(const Command& c, std::string_view name) {
  for (const auto& f : c.fields)
    if (f.name == name) return &f;
  return nullptr;
}
// The index of `value` in a choice field's list, which is the order of the
// enum it stands for.
inline constexpr std::optional<std::size_t> choice_index(const Field& f, std::string_view value) {
  for (std::size_t i = 0; i < f.choices.size(); ++i)
    if (f.choices[i] == value) return i;
  return std::nullopt;
}

}  // namespace hydro::ops
