#pragma once
// Sensor conversion and plausibility: raw ADC counts and sonar echo times in,
// engineering units and a health verdict out. Pure functions plus one small
// stateful filter per channel; time comes in as an argument.
#include <array>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <vector>

namespace hydro::core {

using MonoMs = std::int64_t;  // monotonic milliseconds (steady clock or virtual)

// The Mega's 10-bit ADC: counts = V * 1024 / Vref (ATmega2560 datasheet and
// DFRobot's sample code), so V = counts * Vref / 1024.
double adc_to_volts(int adc_counts, double vref_v);

// pH from probe volts. Without calibration points: SEN0161's default
// pH = slope * V + offset (DFRobot: 3.5 pH/V, offset 0). With 2 points: the line
// through them. With 3 points (e.g. buffers 4, 7, 10): two segments meeting at
// the middle point, because a probe's acid and alkaline slopes differ.
struct PhCalPoint {
  double volts = 0;
  double ph = 0;
};
struct PhConversion {
  double slope_ph_per_v = 3.5;
  double offset_ph = 0.0;
  std::vector<PhCalPoint> points;  // empty, 2 or 3, strictly increasing volts
};
double ph_from_volts(const PhConversion& conv, double volts);

// DFRobot SEN0244 (Gravity TDS): the probe voltage is first compensated to
// 25 °C with 2 %/°C, then tds = (133.42 V^3 - 255.86 V^2 + 857.39 V) * 0.5 * K.
double tds_ppm_from_volts(double volts, double temperature_c, double k_factor);

// Analog temperature input. LM35: 10 mV/°C from 0 °C. TMP36: 10 mV/°C with
// 500 mV at 0 °C. `fixed`: no sensor; the configured value is used.
enum class TemperatureSensor : std::uint8_t { lm35, tmp36, fixed };
double temperature_c_from_volts(TemperatureSensor sensor, double volts);

// HC-SR04: distance from the round-trip echo time. `fixed` uses the datasheet's
// us_per_cm (58 us/cm, i.e. sound at ~343 m/s); `temperature` uses
// c = 331.3 + 0.606 T m/s, which matters by ~1 cm over 30 cm between 10 and 35 °C.
enum class SoundSpeed : std::uint8_t { fixed, temperature };
double distance_cm_from_echo(int echo_us, SoundSpeed mode, double us_per_cm,
                             double temperature_c);

// Reservoir geometry: the sonar looks down from sensor_height_cm above the
// bottom. A table (distance -> volume, measured by filling with known amounts)
// replaces the geometry for irregular tanks.
enum class ReservoirShape : std::uint8_t { rectangular, cylindrical, table };
struct VolumePoint {
  double distance_cm = 0;
  double volume_l = 0;
};
// Defaults: the paper's 25 L bucket, 30 cm across, sonar 40 cm above the floor
// (the same tank firmware-bridge/sim models).
struct Reservoir {
  ReservoirShape shape = ReservoirShape::cylindrical;
  double length_cm = 40, width_cm = 30;  // rectangular
  double diameter_cm = 30;               // cylindrical
  double sensor_height_cm = 40;
  double capacity_l = 25;
  std::vector<VolumePoint> table;  // strictly increasing distance, decreasing volume
};
// Volume of water for a measured distance; never negative. A table is
// interpolated linearly and clamped at its ends.
double volume_l_from_distance(const Reservoir& r, double distance_cm);

// ---- plausibility ----
struct Plausibility {
  double min = 0, max = 0;  // physically possible range of the converted value
  double spike = 0;         // a sample further than this from the median is a spike
  double stuck_band = 0;    // "no change" means staying within this band...
  double stuck_s = 0;       // ...for this long (0 = stuck detection off)
};
struct FilterConfig {
  int window = 5;       // median over the last N good samples
  int fault_after = 3;  // consecutive bad samples (NA, out of range, spike) -> fault
  int clear_after = 5;  // consecutive good samples -> fault cleared
};

enum class SensorFault : std::uint8_t { none, na, range, spike, stuck, stale };
const char* to_string(SensorFault f);

// The four measured quantities, in the order of every per-sensor array. Their
// names are the status keys and the prefixes of history's fault names
// ("ph_stuck", "volume_stale").
enum class Sensor : std::uint8_t { ph, tds, temperature, volume };
inline constexpr std::size_t kSensorCount = 4;
inline constexpr std::array<Sensor, kSensorCount> kSensors{Sensor::ph, Sensor::tds,
                                                           Sensor::temperature, Sensor::volume};
inline constexpr std::size_t index(Sensor s) { return static_cast<std::size_t>(s); }
const char* to_string(Sensor s);

// A step the controller itself is causing: a dose it has just started moves
// this reading `direction`, by at most `max_step` (channel units) from the
// median at the dose, until `until_ms` (the mix has settled). Without it a
// large dose reads as a spike and raises a sensor alarm against the dose.
enum class StepDirection : std::uint8_t { up, down };
struct ExpectedStep {
  StepDirection direction = StepDirection::up;
  double max_step = 0;
  MonoMs until_ms = 0;
};

// One sensor channel: median filter plus plausibility. Bad samples never enter
// the median, so a single glitch cannot move a dose.
class SensorChannel {
 public:
  SensorChannel(Plausibility limits, FilterConfig filter, std::string unit);

  // One sample; nullopt = NA (the firmware flagged a rail or no echo).
  void add(MonoMs now, std::optional<double> value);
  // No sample at all for stale_ms -> stale fault. `since` is when samples
  // could first be expected (start, or the link coming back).
  void check_stale(MonoMs now, MonoMs since, MonoMs stale_ms);
  // Until step.until_ms a sample beyond the spike limit in step.direction,
  // within max_step (plus the spike limit) of the median now, is the dose
  // arriving, not a spike. A jump the other way, NA and out of range are as
  // ever. Steps expected while one is pending add up (from the first one's
  // median); the window ends at the latest until_ms.
  void expect_step(MonoMs now, const ExpectedStep& step);
  void reset();
  // The medium changed (the tank was refilled): forget the readings and any
  // fault of them, as reset(), but not when the last sample came (staleness).
  void relearn();

  [[nodiscard]] bool healthy() const { return fault_ == SensorFault::none; }
  [[nodiscard]] SensorFault fault() const { return fault_; }
  [[nodiscard]] const std::string& fault_detail() const { return detail_; }
  // Median of the filter window; nullopt while faulty or before any good sample.
  [[nodiscard]] std::optional<double> value() const;
  // Median of the last n good samples if all of them arrived at or after
  // `since` and they agree within `spread`; nullopt otherwise (not settled).
  [[nodiscard]] std::optional<double> settled(MonoMs since, int n, double spread) const;
  // Median of the newest n good samples minus the median of the n before
  // them, all arrived at or after `since`; nullopt until there are 2n.
  [[nodiscard]] std::optional<double> drift(MonoMs since, int n) const;

 private:
  struct Sample {
    MonoMs at;
    double value;
  };
  void bad(SensorFault kind, std::string detail);
  [[nodiscard]] double window_median() const;
  [[nodiscard]] double compute_median() const;
  void set_fault(SensorFault kind, std::string detail);
  // True when v, further than the spike limit from med, is the expected step.
  [[nodiscard]] bool expected_step(MonoMs now, double v, double med) const;

  // The steps expected now, both ways, from the median when the first came.
  struct StepWindow {
    double from = 0;
    double up = 0, down = 0;  // largest plausible move each way
    MonoMs until_ms = 0;
  };

  Plausibility limits_;
  FilterConfig filter_;
  std::string unit_;
  std::deque<Sample> good_;  // newest last; at most max(window, history) entries
  mutable std::optional<double> median_;  // window_median() of good_, until good_ changes
  std::optional<MonoMs> last_sample_ms_;
  int consecutive_bad_ = 0;
  int consecutive_good_ = 0;
  double stuck_ref_ = 0;
  MonoMs stuck_since_ = 0;
  SensorFault fault_ = SensorFault::none;
  std::string detail_;
  std::optional<StepWindow> step_;
};

}  // namespace hydro::core
