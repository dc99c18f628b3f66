#pragma once
// The pure controller of hydrod: no I/O, no clock of its own. The edge
// (daemon/app) feeds it events with the current time and carries out the
// actions it returns. The same object runs in the daemon, in unit tests with a
// virtual clock, and in benchmarks. docs/control.md describes the state
// machine and every policy rule.
#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "hydro/core/config.hpp"
#include "hydro/core/drift.hpp"
#include "hydro/core/response.hpp"
#include "hydro/core/sensors.hpp"

namespace hydro::core {

struct Now {
  MonoMs mono_ms = 0;
  std::int64_t wall_ms = 0;       // unix epoch ms, for day boundaries and records
  std::int32_t utc_offset_s = 0;  // local day = floor((wall_ms/1000 + utc_offset_s) / 86400)
};
std::int64_t local_day(const Now& now);

// One READ reply from the firmware. nullopt = the firmware flagged it NA.
struct RawSample {
  std::optional<int> ph_adc, tds_adc, temp_adc;  // 0..1023
  std::optional<int> echo_us;                    // HC-SR04 echo time
};

// The FIS, bound by the app (CORE does not link it). An output whose rules did
// not fire, or that is not finite, counts as 0 ms.
struct FisOutput {
  double ph_up_ms = 0, ph_down_ms = 0, ab_mix_ms = 0;
  bool ph_up_fired = false, ph_down_fired = false, ab_mix_fired = false;
};
using FisFunction = std::function<FisOutput(double ph, double tds_ppm)>;

// ---- actions (decisions out) ----
// Carry them out in order. After every call, if persistent_revision() moved,
// store persistent() BEFORE carrying out a SendPulse: the dose is already
// counted in today's totals.
//  SendPulse    record the dose (pending) in history, then send PULSE <pump> <ms>;
//               report OK with on_pulse_accepted, ERR/NAK with
//               on_pulse_rejected, the DONE event with on_pulse_done.
//  SendStop     send STOP (all relays off); no reply needed by the core.
//  AlarmRaised  history/telemetry event alarm_raised.
//  AlarmCleared history/telemetry event alarm_cleared (also after an ack of a
//               latched alarm).
//  CycleEvent   history/telemetry event "cycle" (a transition, or from == to
//               for news within a state).
//  FillStarted  history fill record and event fill_started; always right
//               after the CycleEvent into `filling`.
//  FillFinished closes that record (event fill_finished); always right after
//               the CycleEvent out of `filling`, whatever ended it.
//  BottleEvent  history/telemetry event "bottle": a bottle's size was stated
//               or it was refilled (the tracked mL start again from there).
struct SendPulse {          // app: record dose (pending) in history, then send PULSE
  std::int64_t dose_id;     // unique, monotonically increasing across restarts
  Pump pump;
  int pulse_ms;
  double volume_ml;
  std::string reason;       // e.g. "fis: ph=4.54 tds=272 ppm", "manual", "fill: 18.7 L < 19 L"
  // The pump's bottle after this dose, when its size was stated ("Know the
  // bottles"): the dose's record and event carry it into history and MQTT.
  std::optional<double> bottle_remaining_ml, bottle_days_left;
};
struct SendStop { std::string reason; };  // app: send STOP (all relays off)
struct AlarmRaised { std::int64_t alarm_id; std::string code; std::string message; };
struct AlarmCleared { std::int64_t alarm_id; std::string code; };
enum class CycleState : std::uint8_t {
  starting, idle, measuring, dosing, mixing, filling, paused, link_down, sensor_fault, lockout
};
const char* to_string(CycleState s);
struct CycleEvent {
  CycleState from, to;
  std::string detail;
};
// How a fill ended. The lockouts name their alarm (fill_<outcome>).
enum class FillOutcome : std::uint8_t {
  target_reached,  // the level reached level.target_l
  timeout,         // level.max_fill_s of pumping without reaching it
  no_rise,         // the level did not rise by min_rise_l within no_rise_s
  hourly_limit,    // level.max_fill_per_hour_s used up
  capacity,        // pumped what the bucket holds above the start volume
  stopped,         // anything else: sensor fault, pause, link down, reload, daily cap
};
const char* to_string(FillOutcome o);
struct FillStarted {
  std::optional<double> volume_l;  // the trusted level it starts from
  std::string reason;
};
struct FillFinished {
  FillOutcome outcome = FillOutcome::stopped;
  std::optional<double> volume_l;  // the filtered level when it ended
  std::string detail;
};
enum class BottleChange : std::uint8_t { set, refill };
const char* to_string(BottleChange c);
struct BottleEvent {
  Pump pump = Pump::ph_up;
  BottleChange change = BottleChange::set;
  double size_ml = 0;  // the stated size: what the bottle holds now
  std::optional<double> use_ml_per_day, days_left;
};
using Action = std::variant<SendPulse, SendStop, AlarmRaised, AlarmCleared, CycleEvent,
                            FillStarted, FillFinished, BottleEvent>;
using Actions = std::vector<Action>;

// ---- state that survives a restart ----
struct DayTotal {
  std::int64_t ms = 0;
  double ml = 0;
};
struct Alarm {
  std::int64_t id = 0;
  std::string code;     // e.g. "sensor_ph", "no_effect_ph_up", "fill_timeout"
  std::string message;  // why, in words
  std::int64_t raised_at_ms = 0;  // wall clock
  bool acked = false;
  // Latched alarms stay until acknowledged; the others clear themselves when
  // their condition goes away (acknowledging only silences them).
  bool latched = false;
  std::optional<Pump> lockout;  // latched alarm that blocks this pump until acked
};
enum class PhDirection : std::uint8_t { none, up, down };
struct FillRecord {
  std::int64_t wall_ms = 0;  // when the water pulse was sent
  std::int64_t ms = 0;
};
// What hydrod knows of a dosing pump's bottle (docs/control.md, "Know the
// bottles"): the size the grower last stated, what the doses sent since
// have left of it, and the pump's use per hour over the trailing window.
struct UseBucket {
  std::int64_t hour = 0;  // wall_ms / 3,600,000
  double ml = 0;
};
inline constexpr std::int64_t kBottleUseWindowH = 72;  // use per day over the last 3 days
struct BottleState {
  std::optional<double> size_ml;  // the last stated size; nullopt: never stated
  double remaining_ml = 0;        // size_ml less the doses sent since (with size_ml only)
  // Automatic doses in a row whose settled move was far below the least the
  // learned response expected (bottle_empty after kDryDoses).
  int dry_doses = 0;
  std::vector<UseBucket> use;  // mL sent per hour, the last kBottleUseWindowH hours
  std::optional<std::int64_t> use_since_ms;  // wall clock when the use was first tracked
};
// UTC offsets run from -12:00 to +14:00; this bound leaves room for any zone.
inline constexpr std::int32_t kMaxUtcOffsetS = 18 * 3600;
struct PersistentState {
  std::optional<std::int64_t> day;  // local day the totals belong to
  // The UTC offset `day` was counted under: the day ends at the later of its
  // midnight under this offset and under the present one, so a change of
  // time zone (or a restart under another TZ) never ends it early.
  std::optional<std::int32_t> day_utc_offset_s;
  std::array<DayTotal, kPumpCount> today{};
  std::int64_t last_dose_id = 0;   // every dose id <= this is counted in `today`
  std::int64_t last_alarm_id = 0;
  std::vector<Alarm> alarms;       // open alarms, oldest first
  std::array<int, kPumpCount> no_effect{};  // consecutive doses without effect
  PhDirection last_ph_direction = PhDirection::none;
  std::vector<FillRecord> fills;   // water pulses of the last hour
  bool paused = false;
  std::optional<Band> band;        // operator's set_band, overrides the config
  ResponseState response;          // what the doses taught (adaptive dosing)
  std::optional<std::int64_t> last_ph_dose_ms;  // wall clock of the last pH Up/Down pulse
  std::array<BottleState, kDosingPumpCount> bottles{};  // by index(Pump)
  double water_l = 0;  // litres the water pump has sent, ever: top-ups (Forgetting)
};
nlohmann::json to_json(const PersistentState& s);
// Throws std::runtime_error naming the bad field.
PersistentState persistent_state_from_json(const nlohmann::json& j);

// A dose the app recorded as pending (PULSE maybe sent) before a crash; passed
// to on_start so it is counted if the persisted totals do not include it yet.
struct PendingDose {
  std::int64_t dose_id = 0;
  Pump pump = Pump::ph_up;
  int pulse_ms = 0;
  double volume_ml = 0;
  std::int64_t wall_ms = 0;  // when it was recorded
};

// ---- status ----

struct PumpStatus {
  bool on = false;
  int remaining_ms = 0;
  bool locked_out = false;
  DayTotal today;
  std::int64_t max_day_ms = 0;
};
struct SensorStatus {
  std::optional<double> value;  // filtered, nullopt when unknown, faulty or unused
  bool used = true;             // false: temperature `fixed`, or level control disabled
  SensorFault fault = SensorFault::none;
  std::string detail;
};
// Why the last automatic dose was what it was (adaptive dosing).
struct DoseShaping {
  Pump pump = Pump::ph_up;
  double fis_ms = 0;     // what the FIS said
  int sent_ms = 0;       // what was sent (after shaping and the caps)
  double from = 0;       // the reading it was decided on (pH or ppm)
  double predicted = 0;  // the model's median after the dose
  double low = 0, high = 0;  // central 95 %
  double target = 0;     // the band centre it aimed at
  bool far_edge_limited = false;
  int learned_doses = 0;
  std::int64_t wall_ms = 0;
};
struct BottleStatus {
  std::optional<double> size_ml, remaining_ml;  // with a stated size only
  double use_ml_per_day = 0;                    // over the trailing window
  std::optional<double> days_left;              // remaining at that use (use > 0)
  std::optional<double> low_ml;                 // bottle_low below this (stated size)
};
struct Status {
  std::optional<double> ph, tds_ppm, temperature_c, volume_l;
  std::optional<double> readings_age_s;
  std::optional<double> ph_v, tds_v;  // last probe volts, for calibration
  std::array<PumpStatus, kPumpCount> pumps{};
  CycleState cycle_state = CycleState::starting;
  std::string cycle_detail;
  std::optional<double> next_step_in_s;
  bool paused = false;
  Band band;
  std::string band_source;  // "config", "profile" (a crop profile) or "operator"
  conductivity::TdsScale tds_scale = conductivity::kDefaultScale;  // for EC beside ppm
  std::array<SensorStatus, kSensorCount> sensors{};  // by index(Sensor)
  std::vector<Alarm> alarms;
  bool alarm_active = false;  // an open alarm nobody has acknowledged yet
  bool adaptive = false;
  // The learned response per dosing pump at the present reading and volume.
  std::array<ResponseSummary, kDosingPumpCount> response{};
  std::optional<DoseShaping> last_shaping;
  std::array<BottleStatus, kDosingPumpCount> bottles{};
  // How the readings drift between doses (adaptive dosing; docs/control.md,
  // "Drift"): pH per day and ppm per day.
  std::optional<DriftRate> ph_drift, tds_drift;
  // DONEs that matched no pulse since hydrod started (the log reports them
  // at most once a minute; this is the whole count).
  std::uint64_t unmatched_done = 0;
};
// The State JSON fields owned by CORE (APP adds "link").
nlohmann::json to_json(const Status& s);

class Controller {
 public:
  Controller(ControllerConfig config, FisFunction fis, PersistentState state = {});

  // Events in. Each returns what to do now.
  Actions on_start(const Now&, const std::vector<PendingDose>& pending = {});
  Actions on_sample(const Now&, const RawSample&);
  Actions on_link(const Now&, bool up);
  Actions on_pulse_accepted(const Now&, std::int64_t dose_id);
  // Only for a definitive refusal (nothing ran); the dose is refunded. A
  // timeout is not a rejection: report the link instead. Who refused names
  // the alarm: the firmware (ERR/NAK) or hydrod (the dose could not be
  // recorded) raise pulse_rejected; a dose cancelled before its PULSE left
  // (a STOP, the link lost meanwhile) raises none.
  enum class Refusal { firmware, daemon, cancelled };
  Actions on_pulse_rejected(const Now&, std::int64_t dose_id, const std::string& reason,
                            Refusal by = Refusal::firmware);
  // How the firmware says a relay went off (DONE end=..., commands.def).
  using DoneEnd = protocol::PulseEnd;
  // A DONE that matches no pulse in flight is counted and reported at most
  // once a minute: a flood of spoofed DONEs must not write a history row and
  // a log line each.
  Actions on_pulse_done(const Now&, Pump, int pulse_ms, DoneEnd end = DoneEnd::timer);
  [[nodiscard]] std::uint64_t unmatched_done_count() const { return unmatched_done_; }
  Actions on_tick(const Now&);  // app calls this at least every 100 ms

  // Operator commands (socket, MQTT, Blynk all go through these). They
  // validate against caps and lockouts and never bypass them.
  struct CommandResult { bool ok; std::string error; Actions actions; };
  CommandResult manual_dose(const Now&, Pump, int pulse_ms);
  CommandResult manual_dose_ml(const Now&, Pump, double volume_ml);
  CommandResult pause(const Now&);
  CommandResult resume(const Now&);
  CommandResult ack_alarm(const Now&, std::int64_t alarm_id);
  // A TDS bound in ppm or in EC (mS/cm, at sensors.tds.ec_scale); the
  // request parser refuses both for one bound.
  struct BandChange {
    std::optional<double> ph_min, ph_max, tds_min_ppm, tds_max_ppm;
    std::optional<double> ec_min_ms_cm, ec_max_ms_cm;
  };
  CommandResult set_band(const Now&, const BandChange&);
  // The band of a crop profile (hydro/core/profiles.hpp), in place of the
  // config's control band; nullopt goes back to the config's. With a
  // `label` it is a change of profile: it drops an operator's set_band (a
  // new stage is a new target) and is logged as a cycle event; without, it
  // restores the band at start. Doses still follow the normal policy: the
  // band only gates the FIS (profiles.cpp).
  CommandResult set_profile_band(const Now&, std::optional<Band> band, const std::string& label);
  // Alarms the app judges: probe health (probe_worn, calibration_due:
  // hydro/core/probe_health.hpp) and the firmware's FAILSAFE latch
  // (firmware_failsafe): raised with `message`, cleared without.
  // Not latched; acknowledging silences them.
  CommandResult set_app_alarm(const Now&, std::string_view code, std::optional<std::string> message);
  // Forgets what the doses taught about one pump (a new bottle), or about all
  // of them (nullopt: the tank was refilled). `why` goes into the cycle event.
  // `refill`: the tank was emptied and refilled (every pump): the bottles'
  // strengths are kept, the buffer becomes a prior (forget_tank). Else the
  // pump's (or every pump's) learned doses are forgotten.
  CommandResult reset_response(const Now&, std::optional<Pump> pump, const std::string& why,
                               bool refill = false);

  // The grower filled `pump`'s bottle: with `size_ml` it holds that much
  // (a new size), without it is back to the last stated size (a refill). It
  // clears the bottle's alarms and lifts a bottle_empty lockout.
  CommandResult set_bottle(const Now&, Pump pump, std::optional<double> size_ml);

  // Config reload: totals, alarms and lockouts are kept; a cycle in progress
  // is finished under the new limits; sensor filters restart.
  Actions reconfigure(const Now&, ControllerConfig config);

  // `full` adds what adaptive dosing learned (Status::response): a
  // millisecond of likelihood sums, which a status line, a reading row or a
  // command's reply need not pay for, 1,500 times in an MQTT flood.
  enum class Detail { full, brief };
  [[nodiscard]] Status status(const Now&, Detail detail = Detail::full) const;
  // The band in force (operator's, the crop profile's, or the config's).
  [[nodiscard]] const Band& band() const {
    return ps_.band ? *ps_.band : profile_band_ ? *profile_band_ : cfg_.control.band;
  }
  [[nodiscard]] const PersistentState& persistent() const { return ps_; }
  // Increments whenever persistent() changes; store it when it moved.
  [[nodiscard]] std::uint64_t persistent_revision() const { return revision_; }
  [[nodiscard]] CycleState state() const { return state_; }

 private:
  // expected_move: the model's median move (pH or ppm) for an adaptive
  // dose, 0 for a plain one.
  // assured_move: the least move the model expects (its 2.5 % quantile),
  // 0 without a model: the dry-bottle check judges the dose against it.
  struct Planned {
    Pump pump;
    int pulse_ms;
    std::string reason;
    double expected_move = 0;
    double assured_move = 0;
    bool aimed = false;  // a dose held near the centre (plan's Aim)
  };
  struct Inflight {
    std::int64_t dose_id;
    Pump pump;
    int pulse_ms;
    MonoMs sent_ms;
    std::optional<MonoMs> accepted_ms;
    bool manual;
    double volume_ml;
  };
  struct Effect {
    double ph_before = 0, tds_before = 0, volume_l = 0;
    std::array<bool, kPumpCount> dosed{};
    std::array<int, kPumpCount> ms{};
    std::array<double, kPumpCount> expected_move{};  // from Planned
    std::array<double, kPumpCount> assured_move{};   // from Planned
    std::array<bool, kPumpCount> aimed{};             // from Planned
    std::int64_t wall_ms = 0;  // when the reading before was taken (the drift since)
  };
  struct Decision { double ph = 0, tds_ppm = 0, volume_l = 0; };
  // room_ms: pumping that the bucket can take above the trusted start volume
  // (capacity_l - start_l at the water pump's rate), whatever the sonar says.
  struct Fill {
    double start_l = 0;
    std::int64_t pumped_ms = 0;
    MonoMs measure_since = 0;
    std::int64_t room_ms = 0;
  };
  struct TrustedVolume { double volume_l; MonoMs at_ms; };
  // nullopt (and alarm level_implausible) when `vol` fell faster than
  // physics allows since the last trusted volume.
  std::optional<double> plausible_volume(const Now&, Actions&, std::optional<double> vol);
  const Alarm* open_alarm(std::string_view code) const;  // nullptr when none is open

  void advance(const Now&, Actions&);
  bool step(const Now&, Actions&);
  bool step_measuring(const Now&, Actions&);
  bool step_dosing(const Now&, Actions&);
  bool step_filling(const Now&, Actions&);
  bool step_waiting(const Now&, Actions&);
  void enter(const Now&, Actions&, CycleState to, std::string detail,
             std::optional<MonoMs> deadline = std::nullopt);
  void abort_cycle();
  void evaluate_effect(const Now&, Actions&, std::optional<double> ph, std::optional<double> tds);
  void plan_ph(const Now&, const FisOutput&, double ph, const std::string& why,
               std::vector<std::string>& notes, bool& blocked);
  // probe_health.cpp: false (and probe_suspect raised) when a pH dose's
  // response is implausible for a working probe; it is then not learned.
  bool probe_response_plausible(const Now&, Actions&, const Effect&, std::optional<double> ph);
  // Where the model aims a dose, and the far side it must not cross (by
  // default the band centre and the band's guarded far edge).
  struct Aim { double target, far; };
  void plan(const Now&, Pump, double fis_ms, const std::string& why, std::vector<std::string>& notes,
            bool& blocked, std::optional<Aim> aim = std::nullopt);
  // adaptive.cpp: a small dose ahead of the drift, inside the band.
  void plan_ahead(const Now&, double ph, const std::string& why, std::vector<std::string>& notes,
                  bool& blocked);
  // The readings of a decision, into the drift fits.
  void observe_drift(const Now&, std::optional<double> ph, std::optional<double> tds);
  // adaptive.cpp: learning, shaping, the reversal hold, the drift wait.
  void learn(const Now&, Pump, double before, double after, const Effect&);
  [[nodiscard]] ResponsePrior response_prior(const Now&) const;
  // The model of a dosing pump when adaptive dosing plans this decision.
  [[nodiscard]] std::optional<PumpResponse> response_model(const Now&, Pump) const;
  [[nodiscard]] ShapedDose shape_dose(const PumpResponse&, Pump, std::optional<Aim> aim) const;
  std::string record_shaping(const Now&, const PumpResponse&, Pump, double fis_ms, int sent_ms,
                             const ShapedDose&);
  [[nodiscard]] bool reversal_hold_over(const Now&) const;
  [[nodiscard]] bool still_moving(const Now&, MonoMs since) const;
  void fill_response_status(const Now&, Status&) const;
  bool fill_needed() const;
  void finish_fill(const Now&, Actions&, FillOutcome, std::string detail);
  void send_pulse(const Now&, Actions&, Pump, int pulse_ms, std::string reason, bool manual);
  // dose_steps.cpp: tells the channels a pulse moves to expect its step.
  void expect_dose_step(const Now&, Pump, int pulse_ms);
  void roll_day(const Now&);
  // controller_bottles.cpp: a dose's mL off its bottle (negative: a refund),
  // the dry-bottle check of a judged dose, the bottles' alarms and status.
  void count_bottle(const Now&, Pump, double ml);
  void judge_dry(const Now&, Actions&, Pump, double moved, double assured);
  void update_bottle_alarms(const Now&, Actions&);
  [[nodiscard]] BottleStatus bottle_status(const Now&, Pump) const;
  void update_condition_alarms(const Now&, Actions&);
  void raise(const Now&, Actions&, const std::string& code, std::string message,
             bool latched = false, std::optional<Pump> lockout = std::nullopt);
  void clear(Actions&, const std::string& code);
  bool locked(Pump) const;
  bool decision_sensor_ok(Pump) const;
  std::int64_t day_remaining_ms(Pump) const;
  std::int64_t fill_ms_last_hour(const Now&) const;
  std::optional<std::string> manual_check(const Now&, Pump, int pulse_ms) const;
  // controller_level.cpp: manual water obeys what limits an automatic fill
  // (a trusted, settled level; the room below high_l; the hourly limit).
  std::optional<std::string> manual_water_check(const Now&, int pulse_ms) const;
  // Why the volume cannot be trusted now, or nullopt (level control on, the
  // sonar healthy, with a reading if `need_reading`, no unacknowledged
  // level_implausible).
  std::optional<std::string> volume_untrusted(bool need_reading) const;
  double temperature_for_compensation() const;
  void touch() { ++revision_; }

  ControllerConfig cfg_;
  FisFunction fis_;
  PersistentState ps_;
  std::uint64_t revision_ = 0;

  SensorChannel ph_, tds_, temp_, vol_;
  std::optional<MonoMs> last_sample_ms_;
  std::optional<double> ph_v_, tds_v_;
  MonoMs samples_expected_since_ = 0;  // start or link up: staleness counts from here

  bool started_ = false;
  bool link_up_ = false;
  MonoMs link_down_since_ = 0;
  CycleState state_ = CycleState::starting;
  std::string detail_;
  MonoMs state_since_ = 0;
  std::optional<MonoMs> deadline_;
  std::vector<Planned> queue_;
  std::optional<Inflight> inflight_;
  std::uint64_t unmatched_done_ = 0;
  std::uint64_t unmatched_done_reported_ = 0;
  std::optional<MonoMs> unmatched_done_reported_ms_;
  std::optional<Effect> effect_;
  std::optional<Fill> fill_;
  FillOutcome fill_outcome_ = FillOutcome::stopped;  // set by finish_fill for enter()
  std::optional<TrustedVolume> trusted_volume_;
  std::optional<Decision> decision_;        // the reading the present plan is made for
  std::optional<DoseShaping> last_shaping_;
  std::optional<Band> profile_band_;  // set_profile_band; the app restores it at start
  // Not persisted: a restart learns the drift again within hours, and the
  // edge margin's trims hold the band meanwhile.
  DriftEstimator ph_drift_, tds_drift_;
  std::optional<Pump> last_ph_pump_;  // the last pH pump sent (predictive doses follow it)
  // Readings in a row the drift fits refused as spikes (a third starts a
  // new stretch: a step), and whether this decision's pH was one.
  int ph_outliers_ = 0, tds_outliers_ = 0;
  bool ph_outlier_now_ = false;
};

}  // namespace hydro::core
