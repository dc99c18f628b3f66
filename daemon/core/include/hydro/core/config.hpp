#pragma once
// The controller's configuration: root keys `sensors`, `control`, `dosing` and
// `level` of hydrod's config file. Every key has a documented default
// (docs/control.md); parse_controller_config validates ranges and cross-field
// consistency and reports every problem with its JSON path.
#include <array>
#include <cstdint>
#include <optional>

#include "hydro/common/conductivity.hpp"
#include "hydro/common/config_reader.hpp"
#include "hydro/common/crops.hpp"
#include "hydro/core/sensors.hpp"
#include "hydro/protocol/codec.h"

namespace hydro::core {

// The pumps are the relay channels of the serial protocol's table
// (commands.def): same names, same numbers, checked below.
enum class Pump : std::uint8_t { ph_up = 0, ph_down = 1, ab_mix = 2, water = 3 };
inline constexpr int kPumpCount = 4;
inline constexpr std::array<Pump, kPumpCount> kPumps{Pump::ph_up, Pump::ph_down, Pump::ab_mix,
                                                     Pump::water};
static_assert(kPumpCount == protocol::kChannelCount, "core::Pump and commands.def disagree");
#define HYDRO_CHANNEL(index, name, max_ms, dosing)                     \
  static_assert(static_cast<int>(Pump::name) == (index) &&             \
                    static_cast<int>(kPumps[index]) == (index),        \
                "core::Pump::" #name " is not channel " #index " of commands.def");
#include "hydro/protocol/commands.def"
const char* to_string(Pump p);  // "ph_up", ...: the channel's wire name
std::optional<Pump> pump_from_string(std::string_view s);
inline constexpr std::size_t index(Pump p) { return static_cast<std::size_t>(p); }
inline constexpr protocol::Channel channel(Pump p) { return static_cast<protocol::Channel>(p); }
inline constexpr Pump pump(protocol::Channel c) { return static_cast<Pump>(c); }

// The firmware's compiled per-pulse maximum (commands.def; HELLO max_*): a
// PULSE above it is rejected, so no configured cap may exceed it.
inline constexpr int firmware_max_ms(Pump p) {
  return static_cast<int>(protocol::max_pulse_ms(channel(p)));
}

struct SensorsConfig {
  double vref_v = 5.0;
  double stale_s = 10;
  FilterConfig filter;
  PhConversion ph;
  Plausibility ph_limits{1.0, 13.0, 1.0, 0.001, 1800};
  double tds_k = 1.0;
  // ppm = EC x this factor: what "ppm" means here (sensors.tds.ec_scale).
  conductivity::TdsScale tds_scale = conductivity::kDefaultScale;
  Plausibility tds_limits{0.0, 3000.0, 300.0, 0.5, 1800};
  TemperatureSensor temperature_sensor = TemperatureSensor::lm35;
  double fixed_temperature_c = 25.0;  // used when the sensor is `fixed`, NA or faulty
  Plausibility temperature_limits{0.0, 50.0, 5.0, 0.0, 0};
  SoundSpeed sound_speed = SoundSpeed::fixed;
  double us_per_cm = 58.0;
  Plausibility volume_limits{0.0, 27.5, 3.0, 0.0, 0};  // max defaults to 1.1 x capacity
};

struct Band {
  double ph_min = 5.5, ph_max = 6.5;              // paper: kale, pH 5.5-6.5
  double tds_min_ppm = 1050, tds_max_ppm = 1400;  // paper: TDS 1050-1400 ppm
};

// Adaptive dosing: the chance per dose of crossing the band's (guarded) far
// edge that a dose may take (docs/control.md, "Trade-off of far_edge_risk").
inline constexpr double kFarEdgeRisk = 0.02;

struct ControlConfig {
  Band band;
  double mix_s = 60;       // wait after a dose before measuring again (paper: 60 s)
  double recheck_s = 60;   // wait between measurements when nothing was dosed
  int settle_samples = 5;  // fresh samples that must agree before a decision
  double settle_ph = 0.1;
  double settle_tds_ppm = 30;
  double settle_volume_l = 0.3;
  double measure_timeout_s = 300;  // unsettled this long -> alarm
  double link_alarm_s = 10;        // link down this long -> alarm
  // Adaptive dosing (docs/control.md): doses shaped by the learned response
  // of this reservoir. false = the paper's policy exactly.
  bool adaptive = true;
  double reversal_hold_s = 1800;  // adaptive: reversal allowed after this long outside the band
  double prior_spread = 8;        // adaptive: x weaker/stronger than typical before any dose
  double far_edge_risk = kFarEdgeRisk;  // adaptive: P(a dose crosses the far edge) allowed
  // Drift (docs/control.md, "Drift"): with adaptive dosing, small doses
  // ahead of the drift keep pH near the band centre, about this many a day
  // at the present drift; false waits for the band's edge margin.
  bool predictive = true;
  double predict_doses_per_day = 4;
  double drift_memory_days = 2;     // the drift fit forgets with this time constant
  double response_memory_days = 7;  // the learned response forgets with this one (and top-ups)
};

struct PumpConfig {
  double ml_per_s = 55.6;  // paper: 12 V pumps, 200 L/h
  int min_pulse_ms = 50;   // shorter doses are skipped (the pump barely starts)
  int max_dose_ms = 2000;  // per-dose cap (ms; a max_dose_ml key lowers it)
  std::int64_t max_day_ms = 20000;  // per local day (a max_day_ml key lowers it)
};

// A dosing bottle whose strength the grower knows (its label, a made-up
// concentrate): the adaptive prior is centred on it instead of on a typical
// bottle (docs/control.md, "A bottle the grower knows"). Unknown (nullopt) by
// default: nothing in the config claims to know the reservoir.
struct KnownBottle {
  double mol_per_l = 0;  // pH Up: strong base, pH Down: strong acid (mol per litre of bottle)
  double mg_per_l = 0;   // AB mix: dissolved solids (mg per litre of concentrate)
  double spread = 1.2;   // x weaker/stronger at ~2 sigma: the label's and ml_per_s's error
};

struct DosingConfig {
  std::array<PumpConfig, kPumpCount> pumps{
      PumpConfig{55.6, 50, 2000, 20000}, PumpConfig{55.6, 50, 2000, 20000},
      PumpConfig{55.6, 50, 5000, 60000}, PumpConfig{100, 500, 30000, 1800000}};  // water: 360 L/h
  double reversal_margin_ph = 0.3;
  int no_effect_doses = 3;
  double no_effect_ph = 0.05;
  double no_effect_tds_ppm = 20;
  int done_grace_ms = 3000;  // DONE this late -> assume the firmware finished the pulse
  // bottle_low_<pump> once a stated bottle is down to this % of its size
  // (0: never); bottle_empty_<pump> at 0 mL (docs/control.md, "Know the bottles").
  double bottle_low_pct = 20;
  std::array<std::optional<KnownBottle>, kPumpCount> bottles{};  // pumps.<pump>.bottle; water: none
};

struct LevelConfig {
  bool enabled = true;
  Reservoir reservoir;
  double low_l = 19, target_l = 20, high_l = 24;  // paper: 20 L with 1 L tolerance
  double max_fill_s = 300;           // pumping per fill attempt
  double max_fill_per_hour_s = 600;  // pumping in any sliding hour
  double no_rise_s = 60;             // after this much pumping the volume must have...
  double min_rise_l = 0.3;           // ...risen by at least this
  double mix_after_fill_s = 60;
  // Nothing drains the reservoir but plants, evaporation and the NFT
  // channels filling: a settled volume further below the last trusted one
  // than drop_tolerance_l + max_drop_l_per_h x the hours between them is a
  // sonar fault (lost echo, obstruction), not water to replace.
  double max_drop_l_per_h = 5;
  double drop_tolerance_l = 1.5;
};

// Root key `crop` (hydro/core/profiles.hpp, docs/profiles.md): the crop
// profile in force, fixed or by a schedule of local dates. Days are local
// days since 1970-01-01 (core::local_day). The app applies it; the
// controller only sees the band it gives (set_profile_band).
struct ScheduleEntry {
  std::int64_t from_day = 0;              // first local day
  std::optional<std::int64_t> until_day;  // last local day; absent: until the next entry
  const crops::Stage* stage = nullptr;    // never null in a parsed config
};
struct CropConfig {
  const crops::Stage* fixed = nullptr;        // `profile`/`stage`: outside any entry
  std::optional<std::int64_t> planted_day;    // `planted`: day 0 of `day` entries
  std::vector<ScheduleEntry> schedule;        // by from_day, not overlapping
};

// Probe health (root key `probe_health`, docs/configuration.md): when the
// pH probe is worn, due for calibration, or answers a dose implausibly.
struct ProbeHealthConfig {
  double worn_below_pct = 85;      // pH slope below this % of Nernst -> probe_worn
  double calibration_due_days = 30;  // since the last saved calibration -> calibration_due
  bool suspect_check = true;       // probe_suspect, which stops pH dosing until acked
  double suspect_min_ph = 0.3;     // how far outside the expectation a response must be
};

struct ControllerConfig {
  SensorsConfig sensors;
  ControlConfig control;
  DosingConfig dosing;
  LevelConfig level;
  CropConfig crop;
  ProbeHealthConfig probe_health;
};

// Reads root keys sensors, control, dosing, level, crop and probe_health (each optional). Does not
// call root.finish(): the other root keys belong to other components.
ControllerConfig parse_controller_config(hydro::config::ObjectReader& root,
                                         hydro::config::Issues& issues);

// A TDS band bound given as `ppm_key` (ppm) or `ec_key` (EC in mS/cm, at
// `scale`), never both; in ppm. Config sections and profiles share it.
double read_tds_bound(hydro::config::ObjectReader& r, std::string_view ppm_key,
                      std::string_view ec_key, double fallback, conductivity::TdsScale scale);

// Validates an operator's band change the same way as the config.
std::optional<std::string> validate_band(const Band& b);
// ...and within what the sensors read (an operator's set_band).
std::optional<std::string> validate_band(const Band& b, const SensorsConfig& s);

}  // namespace hydro::core
