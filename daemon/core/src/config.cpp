#include "hydro/core/config.hpp"
#include "hydro/core/probe_health.hpp"
#include "hydro/core/profiles.hpp"

#include "hydro/common/limits.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace hydro::core {

using hydro::config::Issues;
using hydro::config::ObjectReader;

namespace {

std::string fmt(double v) {
  std::ostringstream ss;
  ss << v;
  return ss.str();
}

// min<unit>, max<unit>, spike<unit>, stuck_band<unit>, stuck_s of one channel.
Plausibility read_limits(ObjectReader& r, const std::string& unit, const Plausibility& d,
                         double lo, double hi) {
  Plausibility p;
  p.min = r.number("min" + unit, d.min, lo, hi);
  p.max = r.number("max" + unit, d.max, lo, hi);
  p.spike = r.number("spike" + unit, d.spike, 0, hi - lo);
  p.stuck_s = r.number("stuck_s", d.stuck_s, 0, 7 * 86400);
  p.stuck_band = r.number("stuck_band" + unit, d.stuck_band, 0, hi - lo);
  if (p.min >= p.max) r.error("max" + unit, "must be greater than min" + unit + " (" + fmt(p.min) + ")");
  if (p.spike <= 0) r.error("spike" + unit, "must be greater than 0");
  return p;
}

// One coordinate of a point in a point list: its key, member and range.
template <class P>
struct Coordinate {
  const char* key;
  double P::*member;
  double lo, hi;
};

// The array `key` of {a, b} objects, appended to `points`. `out_of_order(points
// so far, next)` says what is wrong with the next point ("" if nothing). The
// array's path, or nullopt when it is absent.
template <class P, class Check>
std::optional<std::string> read_points(ObjectReader& r, std::string_view key, bool required,
                                       Coordinate<P> a, Coordinate<P> b, Issues& issues,
                                       std::vector<P>& points, Check out_of_order) {
  const auto* arr = r.array(key, required);
  if (arr == nullptr) return std::nullopt;
  const auto path = r.child_path(key);
  for (std::size_t i = 0; i < arr->size(); ++i) {
    ObjectReader o(&(*arr)[i], hydro::config::index(path, i), issues);
    P pt;
    pt.*a.member = o.required_number(a.key, a.lo, a.hi);
    pt.*b.member = o.required_number(b.key, b.lo, b.hi);
    o.finish();
    if (const std::string bad = out_of_order(points, pt); !bad.empty())
      issues.error(hydro::config::index(path, i), bad);
    points.push_back(pt);
  }
  return path;
}

void read_ph(ObjectReader r, Issues& issues, SensorsConfig& s) {
  s.ph.slope_ph_per_v = r.number("slope_ph_per_v", s.ph.slope_ph_per_v, -20, 20);
  if (std::fabs(s.ph.slope_ph_per_v) < 0.1)
    r.error("slope_ph_per_v", "must be at least 0.1 pH/V away from 0, got " + fmt(s.ph.slope_ph_per_v) +
                                  ": the reading would not follow the probe");
  s.ph.offset_ph = r.number("offset_ph", s.ph.offset_ph, -14, 14);
  // Each segment must have a slope, all of the same sign: a flat one reads
  // one pH over a range of volts, a bend back gives one reading two pHs.
  const auto path = read_points(
      r, "calibration", false, Coordinate<PhCalPoint>{"volts", &PhCalPoint::volts, 0, 5.5},
      Coordinate<PhCalPoint>{"ph", &PhCalPoint::ph, 0, 14}, issues, s.ph.points,
      [](const std::vector<PhCalPoint>& pts, const PhCalPoint& pt) -> std::string {
        if (!pts.empty() && pt.volts <= pts.back().volts) return "volts must increase from point to point";
        if (!pts.empty() && pt.ph == pts.back().ph) return "ph must change from point to point";
        if (pts.size() >= 2 && (pt.ph > pts.back().ph) != (pts[1].ph > pts[0].ph))
          return "ph must run in the same direction from point to point";
        return {};
      });
  if (path && s.ph.points.size() != 2 && s.ph.points.size() != 3)
    issues.error(*path, "must have 2 or 3 points, got " + std::to_string(s.ph.points.size()));
  s.ph_limits = read_limits(r, "_ph", s.ph_limits, 0, 14);
  r.finish();
}

SensorsConfig read_sensors(ObjectReader r, Issues& issues) {
  SensorsConfig s;
  s.vref_v = r.number("vref_v", s.vref_v, 1.0, 5.5);
  s.stale_s = r.number("stale_s", s.stale_s, 1, 3600);
  s.filter.window = static_cast<int>(r.integer("window", s.filter.window, 1, 15));
  s.filter.fault_after = static_cast<int>(r.integer("fault_after", s.filter.fault_after, 1, 100));
  s.filter.clear_after = static_cast<int>(r.integer("clear_after", s.filter.clear_after, 1, 100));
  read_ph(r.object("ph"), issues, s);
  {
    auto t = r.object("tds");
    s.tds_k = t.number("k", s.tds_k, 0.1, 10);
    const double factor = t.number("ec_scale", conductivity::ppm_per_ms_cm(s.tds_scale), 0, 1000);
    if (auto scale = conductivity::scale_from_factor(factor))
      s.tds_scale = *scale;
    else
      t.error("ec_scale", "must be 500, 640 or 700 (ppm per mS/cm), got " + fmt(factor));
    s.tds_limits = read_limits(t, "_ppm", s.tds_limits, 0, 5000);
    t.finish();
  }
  {
    auto t = r.object("temperature");
    const auto src = t.choice("sensor", "lm35", {"lm35", "tmp36", "fixed"});
    s.temperature_sensor = src == "tmp36"   ? TemperatureSensor::tmp36
                           : src == "fixed" ? TemperatureSensor::fixed
                                            : TemperatureSensor::lm35;
    s.fixed_temperature_c = t.number("fixed_c", s.fixed_temperature_c, 0, 50);
    s.temperature_limits = read_limits(t, "_c", s.temperature_limits, -10, 60);
    t.finish();
  }
  {
    auto t = r.object("sonar");
    s.sound_speed = t.choice("sound_speed", "fixed", {"fixed", "temperature"}) == "temperature"
                        ? SoundSpeed::temperature
                        : SoundSpeed::fixed;
    s.us_per_cm = t.number("us_per_cm", s.us_per_cm, 50, 65);
    s.volume_limits.spike = t.number("spike_l", s.volume_limits.spike, 0.01, 1000);
    s.volume_limits.stuck_s = t.number("stuck_s", s.volume_limits.stuck_s, 0, 7 * 86400);
    s.volume_limits.stuck_band = t.number("stuck_band_l", s.volume_limits.stuck_band, 0, 1000);
    t.finish();
  }
  r.finish();
  return s;
}

ControlConfig read_control(ObjectReader r, conductivity::TdsScale scale) {
  ControlConfig c;
  const auto errors_before_band = r.issue_count();
  c.band.ph_min = r.number("ph_min", c.band.ph_min, 0, 14);
  c.band.ph_max = r.number("ph_max", c.band.ph_max, 0, 14);
  c.band.tds_min_ppm = read_tds_bound(r, "tds_min_ppm", "ec_min_ms_cm", c.band.tds_min_ppm, scale);
  c.band.tds_max_ppm = read_tds_bound(r, "tds_max_ppm", "ec_max_ms_cm", c.band.tds_max_ppm, scale);
  // A bound already refused stands in with its default: judging that band
  // would add an error about numbers nobody wrote.
  if (r.issue_count() == errors_before_band)
    if (auto err = validate_band(c.band)) r.error("ph_min", *err);
  c.mix_s = r.number("mix_s", c.mix_s, 1, 3600);
  c.recheck_s = r.number("recheck_s", c.recheck_s, 1, 86400);
  c.settle_samples = static_cast<int>(r.integer("settle_samples", c.settle_samples, 1, 15));
  c.settle_ph = r.number("settle_ph", c.settle_ph, 0.001, 5);
  c.settle_tds_ppm = r.number("settle_tds_ppm", c.settle_tds_ppm, 0.1, 1000);
  c.settle_volume_l = r.number("settle_volume_l", c.settle_volume_l, 0.01, 100);
  c.measure_timeout_s = r.number("measure_timeout_s", c.measure_timeout_s, 10, 86400);
  c.link_alarm_s = r.number("link_alarm_s", c.link_alarm_s, 0, 3600);
  c.adaptive = r.boolean("adaptive", c.adaptive);
  c.reversal_hold_s = r.number("reversal_hold_s", c.reversal_hold_s, 60, 7 * 86400);
  c.prior_spread = r.number("prior_spread", c.prior_spread, 1.1, 16);
  c.far_edge_risk = r.number("far_edge_risk", c.far_edge_risk, 0.001, 0.5);
  c.predictive = r.boolean("predictive", c.predictive);
  c.predict_doses_per_day = r.number("predict_doses_per_day", c.predict_doses_per_day, 0.5, 48);
  c.drift_memory_days = r.number("drift_memory_days", c.drift_memory_days, 0.25, 30);
  c.response_memory_days = r.number("response_memory_days", c.response_memory_days, 0.5, 365);
  r.finish();
  return c;
}

// pumps.<pump>.bottle: what the grower knows of the bottle (docs/control.md).
std::optional<KnownBottle> read_bottle(ObjectReader& pump_reader, Pump pump) {
  if (!pump_reader.raw("bottle")) return std::nullopt;
  auto r = pump_reader.object("bottle");
  if (pump == Pump::water) {
    pump_reader.error("bottle", "the water pump has no bottle");
    return std::nullopt;
  }
  KnownBottle b;
  if (pump == Pump::ab_mix)
    b.mg_per_l = r.required_number("mg_per_l", 1, 1e6);
  else
    b.mol_per_l = r.required_number("mol_per_l", 0.001, 20);
  b.spread = r.number("spread", b.spread, 1.01, 16);
  r.finish();
  return b;
}

void read_pump(ObjectReader r, Pump pump, PumpConfig& p, std::optional<KnownBottle>& bottle) {
  bottle = read_bottle(r, pump);
  const int fw_max = firmware_max_ms(pump);
  p.ml_per_s = r.number("ml_per_s", p.ml_per_s, 0.01, 10000);
  p.min_pulse_ms = static_cast<int>(r.integer("min_pulse_ms", p.min_pulse_ms, 1, fw_max));
  p.max_dose_ms = static_cast<int>(r.integer("max_dose_ms", p.max_dose_ms, 1, 1000000));
  p.max_day_ms = r.integer("max_day_ms", p.max_day_ms, 0, 86400000);
  if (p.max_dose_ms > fw_max)
    r.error("max_dose_ms", "must not exceed the firmware's maximum pulse for " +
                               std::string(to_string(pump)) + " (" + std::to_string(fw_max) +
                               " ms), got " + std::to_string(p.max_dose_ms));
  // A cap in mL lowers the cap in ms: whichever is stricter wins.
  // Compared as doubles first: a loose mL cap on a slow pump overflows an int.
  if (auto ml = r.optional_number("max_dose_ml", 0.01, 1e6))
    p.max_dose_ms = static_cast<int>(std::min<double>(p.max_dose_ms, *ml / p.ml_per_s * 1000.0));
  if (auto ml = r.optional_number("max_day_ml", 0, 1e9))
    p.max_day_ms = static_cast<std::int64_t>(
        std::min(static_cast<double>(p.max_day_ms), *ml / p.ml_per_s * 1000.0));
  if (p.min_pulse_ms > p.max_dose_ms)
    r.error("min_pulse_ms", "must not exceed the per-dose cap (" + std::to_string(p.max_dose_ms) +
                                " ms)");
  r.finish();
}

DosingConfig read_dosing(ObjectReader r) {
  DosingConfig d;
  {
    auto pumps = r.object("pumps");
    for (Pump p : kPumps)
      read_pump(pumps.object(to_string(p)), p, d.pumps[index(p)], d.bottles[index(p)]);
    pumps.finish();
  }
  d.reversal_margin_ph = r.number("reversal_margin_ph", d.reversal_margin_ph, 0, 7);
  d.no_effect_doses = static_cast<int>(r.integer("no_effect_doses", d.no_effect_doses, 1, 100));
  d.no_effect_ph = r.number("no_effect_ph", d.no_effect_ph, 0, 7);
  d.no_effect_tds_ppm = r.number("no_effect_tds_ppm", d.no_effect_tds_ppm, 0, 5000);
  d.done_grace_ms = static_cast<int>(r.integer("done_grace_ms", d.done_grace_ms, 100, 600000));
  d.bottle_low_pct = r.number("bottle_low_pct", d.bottle_low_pct, 0, 100);
  r.finish();
  return d;
}

Reservoir read_reservoir(ObjectReader r, Issues& issues) {
  Reservoir v;
  const auto shape = r.choice("shape", "cylindrical", {"rectangular", "cylindrical", "table"});
  v.shape = shape == "cylindrical" ? ReservoirShape::cylindrical
            : shape == "table"     ? ReservoirShape::table
                                   : ReservoirShape::rectangular;
  v.capacity_l = r.number("capacity_l", v.capacity_l, 0.1, 100000);
  const bool table = v.shape == ReservoirShape::table;
  const bool cyl = v.shape == ReservoirShape::cylindrical;
  // Keys of another shape are a mistake (a grower editing the wrong one).
  for (const char* key : {"length_cm", "width_cm"})
    if ((table || cyl) && r.has(key)) r.error(key, "is only used by shape rectangular");
  if (!cyl && r.has("diameter_cm")) r.error("diameter_cm", "is only used by shape cylindrical");
  if (table && r.has("sensor_height_cm")) r.error("sensor_height_cm", "is not used by shape table");
  if (!table && r.has("table")) r.error("table", "is only used by shape table");
  v.length_cm = r.number("length_cm", v.length_cm, 1, 10000);
  v.width_cm = r.number("width_cm", v.width_cm, 1, 10000);
  v.diameter_cm = r.number("diameter_cm", v.diameter_cm, 1, 10000);
  v.sensor_height_cm = r.number("sensor_height_cm", v.sensor_height_cm, 1, 1000);
  const auto path = read_points(
      r, "table", table, Coordinate<VolumePoint>{"distance_cm", &VolumePoint::distance_cm, 0, 1000},
      Coordinate<VolumePoint>{"volume_l", &VolumePoint::volume_l, 0, 100000}, issues, v.table,
      [](const std::vector<VolumePoint>& pts, const VolumePoint& pt) -> std::string {
        if (!pts.empty() && (pt.distance_cm <= pts.back().distance_cm || pt.volume_l >= pts.back().volume_l))
          return "distance_cm must increase and volume_l decrease from point to point";
        return {};
      });
  if (path && table && v.table.size() < 2) issues.error(*path, "needs at least 2 points");
  if (!table) {
    const double full = volume_l_from_distance(v, 0.0);
    if (full < v.capacity_l)
      r.error("capacity_l", "is more than the geometry holds below the sensor (" + fmt(full) + " L)");
  }
  r.finish();
  return v;
}

LevelConfig read_level(ObjectReader r, Issues& issues) {
  LevelConfig l;
  l.enabled = r.boolean("enabled", l.enabled);
  l.reservoir = read_reservoir(r.object("reservoir"), issues);
  l.low_l = r.number("low_l", l.low_l, 0, 100000);
  l.target_l = r.number("target_l", l.target_l, 0, 100000);
  l.high_l = r.number("high_l", l.high_l, 0, 100000);
  if (!(l.low_l < l.target_l)) r.error("low_l", "must be below target_l (" + fmt(l.target_l) + " L)");
  if (!(l.target_l < l.high_l)) r.error("high_l", "must be above target_l (" + fmt(l.target_l) + " L)");
  if (!(l.high_l <= l.reservoir.capacity_l))
    r.error("high_l", "must not exceed reservoir.capacity_l (" + fmt(l.reservoir.capacity_l) + " L)");
  l.max_fill_s = r.number("max_fill_s", l.max_fill_s, 1, 86400);
  l.max_drop_l_per_h = r.number("max_drop_l_per_h", l.max_drop_l_per_h, 0, 100000);
  l.drop_tolerance_l = r.number("drop_tolerance_l", l.drop_tolerance_l, 0, 100000);
  l.max_fill_per_hour_s = r.number("max_fill_per_hour_s", l.max_fill_per_hour_s, 1, 3600);
  l.no_rise_s = r.number("no_rise_s", l.no_rise_s, 1, 86400);
  l.min_rise_l = r.number("min_rise_l", l.min_rise_l, 0, 100000);
  l.mix_after_fill_s = r.number("mix_after_fill_s", l.mix_after_fill_s, 0, 3600);
  if (l.max_fill_s > l.max_fill_per_hour_s)
    r.error("max_fill_s", "must not exceed max_fill_per_hour_s (" + fmt(l.max_fill_per_hour_s) + " s)");
  r.finish();
  return l;
}

}  // namespace

double read_tds_bound(ObjectReader& r, std::string_view ppm_key, std::string_view ec_key,
                      double fallback, conductivity::TdsScale scale) {
  if (r.has(ppm_key) && r.has(ec_key)) {
    r.error(ec_key, "give " + std::string(ppm_key) + " or " + std::string(ec_key) + ", not both");
    // Read, so the error above is the pair's only one (not "unknown key").
    r.optional_number(ec_key, 0, limits::kBandEcMaxMsCm);
  } else if (r.has(ec_key)) {
    const auto ec = r.optional_number(ec_key, 0, limits::kBandEcMaxMsCm);
    return ec ? conductivity::ppm_from_ec_ms_cm(*ec, scale) : fallback;
  }
  return r.number(ppm_key, fallback, 0, limits::kBandTdsMaxPpm);
}

namespace {
// The widths are decimal numbers: 14 - 13.8 is 0.1999999999999993 in binary.
constexpr double kWidthTolerance = 1e-9;
}  // namespace

std::optional<std::string> validate_band(const Band& b) {
  if (!(b.ph_min >= 0 && b.ph_max <= 14 && b.ph_max - b.ph_min >= 0.2 - kWidthTolerance))
    return "pH band must lie within 0..14 with ph_max at least 0.2 above ph_min, got " +
           fmt(b.ph_min) + ".." + fmt(b.ph_max);
  if (!(b.tds_min_ppm >= 0 && b.tds_max_ppm <= limits::kBandTdsMaxPpm &&
        b.tds_max_ppm - b.tds_min_ppm >= 10 - kWidthTolerance))
    return "TDS band must lie within 0.." + fmt(limits::kBandTdsMaxPpm) + " ppm with tds_max_ppm at least 10 above tds_min_ppm, got " +
           fmt(b.tds_min_ppm) + ".." + fmt(b.tds_max_ppm);
  return std::nullopt;
}

std::optional<std::string> validate_band(const Band& b, const SensorsConfig& s) {
  if (auto err = validate_band(b)) return err;
  // A band the probe cannot read is a band no reading ever falls in.
  if (b.ph_min < s.ph_limits.min || b.ph_max > s.ph_limits.max)
    return "pH band " + fmt(b.ph_min) + ".." + fmt(b.ph_max) +
           " lies outside what the pH sensor reads (" + fmt(s.ph_limits.min) + ".." +
           fmt(s.ph_limits.max) + ", sensors.ph.min_ph/max_ph)";
  if (b.tds_min_ppm < s.tds_limits.min || b.tds_max_ppm > s.tds_limits.max)
    return "TDS band " + fmt(b.tds_min_ppm) + ".." + fmt(b.tds_max_ppm) +
           " ppm lies outside what the TDS sensor reads (" + fmt(s.tds_limits.min) + ".." +
           fmt(s.tds_limits.max) + " ppm, sensors.tds.min_ppm/max_ppm)";
  return std::nullopt;
}

ControllerConfig parse_controller_config(ObjectReader& root, Issues& issues) {
  ControllerConfig c;
  c.sensors = read_sensors(root.object("sensors"), issues);
  c.control = read_control(root.object("control"), c.sensors.tds_scale);
  c.dosing = read_dosing(root.object("dosing"));
  c.level = read_level(root.object("level"), issues);
  c.crop = read_crop_config(root.object("crop"), issues);
  c.probe_health = read_probe_health(root.object("probe_health"));
  // Volume plausibility follows the reservoir: more than it holds is a bad echo.
  c.sensors.volume_limits.min = 0.0;
  c.sensors.volume_limits.max = c.level.reservoir.capacity_l * 1.1;
  return c;
}

}  // namespace hydro::core
