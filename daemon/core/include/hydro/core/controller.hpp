#pragma once
// CONTRACT DRAFT (owner: daemon/core). The pure controller of hydrod: no I/O,
// no clock of its own. The edge (daemon/app) feeds it events with the current
// time and carries out the actions it returns. The same object runs in the
// daemon, in unit tests with a virtual clock, and in benchmarks.
//
// The owner may refine the details, but keeps these names and this shape
// (events in, std::vector<Action> out) so daemon/app and daemon/telemetry can
// build against it.
#include <cstdint>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace hydro::core {

using MonoMs = std::int64_t;  // monotonic milliseconds (steady clock or virtual)

struct Now {
  MonoMs mono_ms = 0;
  std::int64_t wall_ms = 0;      // unix epoch ms, for day boundaries and records
  std::int32_t utc_offset_s = 0; // local day = floor((wall_ms/1000 + utc_offset_s) / 86400)
};

enum class Pump : std::uint8_t { ph_up = 0, ph_down = 1, ab_mix = 2, water = 3 };
inline constexpr int kPumpCount = 4;
const char* to_string(Pump p);                 // "ph_up", ...
std::optional<Pump> pump_from_string(std::string_view s);

// One READ reply from the firmware. nullopt = the firmware flagged it NA.
struct RawSample {
  std::optional<int> ph_adc, tds_adc, temp_adc;  // 0..1023
  std::optional<int> echo_us;                    // HC-SR04 echo time
};

// ---- actions (decisions out) ----
struct SendPulse {          // app: record dose (pending) in history, then send PULSE
  std::int64_t dose_id;     // unique, monotonically increasing across restarts
  Pump pump;
  int pulse_ms;
  double volume_ml;
  std::string reason;       // e.g. "fis: ph=4.54 tds=272 ppm", "manual", "fill: 18.7 L < 19 L"
};
struct SendStop { std::string reason; };
struct AlarmRaised { std::int64_t alarm_id; std::string code; std::string message; };
struct AlarmCleared { std::int64_t alarm_id; std::string code; };
struct CycleEvent { std::string from_state, to_state, detail; };  // for history and telemetry
using Action = std::variant<SendPulse, SendStop, AlarmRaised, AlarmCleared, CycleEvent>;
using Actions = std::vector<Action>;

// State that must survive a restart (daily totals, lockouts, open alarms,
// the next ids). The app stores it in SQLite and passes it back at start.
struct PersistentState;   // defined by the owner; serialisable to/from JSON
struct ControllerConfig;  // defined by the owner; parsed from the daemon config
struct Status;            // defined by the owner; everything `hydroctl status` shows

class Controller {
 public:
  // Events in. Each returns what to do now.
  Actions on_start(const Now&);
  Actions on_sample(const Now&, const RawSample&);
  Actions on_link(const Now&, bool up);
  Actions on_pulse_accepted(const Now&, std::int64_t dose_id);
  Actions on_pulse_rejected(const Now&, std::int64_t dose_id, const std::string& reason);
  Actions on_pulse_done(const Now&, Pump, int pulse_ms);
  Actions on_tick(const Now&);  // app calls this at least every 100 ms

  // Operator commands (socket, MQTT, Blynk all go through these). They
  // validate against caps and lockouts and never bypass them.
  struct CommandResult { bool ok; std::string error; Actions actions; };
  CommandResult manual_dose(const Now&, Pump, int pulse_ms);
  CommandResult manual_dose_ml(const Now&, Pump, double volume_ml);
  CommandResult pause(const Now&);
  CommandResult resume(const Now&);
  CommandResult ack_alarm(const Now&, std::int64_t alarm_id);
};

}  // namespace hydro::core
