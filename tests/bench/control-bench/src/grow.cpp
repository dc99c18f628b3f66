// control-bench --grow: whole crop cycles (docs/performance.md, "A whole
// grow"). The grow set, the figures per policy, the table, CSV and plots.
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>

#include "format.hpp"
#include "hydro/bench/bench.hpp"
#include "hydro/common/svg.hpp"

namespace hydro::bench {

namespace {

// Water use (L/day at full size) spans lettuce to tomato: a 20 L rack of a
// few plants (docs/reservoir-model.md, "A crop cycle").
reservoir::Crop crop(double water_l_per_day, double base_mmol_per_day, double uptake_ratio, double growth_days) {
  reservoir::Crop c;
  c.water_l_per_day = water_l_per_day;
  c.base_mmol_per_day = base_mmol_per_day;
  c.uptake_ratio = uptake_ratio;
  c.growth_days = growth_days;
  c.light_hours = 16.0;
  c.night_rate = 0.2;
  return c;
}
constexpr double kLettuceL = 0.8, kTomatoL = 2.2;

struct GrowDef {
  std::string name;
  reservoir::Crop crop;
  double alkalinity_meq_per_l;
  double buffer_scale = 1.0;
};

PlantSpec grow_plant(const GrowDef& d) {
  PlantSpec p;
  p.name = d.name;
  p.strengths.buffer_scale = d.buffer_scale;
  GrowSpec g;
  g.params.crop = d.crop;
  g.params.thermal.enabled = true;
  g.params.thermal.swing_c = 4.0;  // 18-26 degC about 22
  g.supply_alkalinity_meq_per_l = d.alkalinity_meq_per_l;
  g.temperature_c = 22.0;
  p.grow = g;
  return p;
}

// A probe that ages as a month of use shows it: 0.2 pH/month of offset,
// the slope towards 90 %, a fouling TDS cell and a few spikes a day.
reservoir::ProbeAgeing ageing(double offset_per_day, std::uint64_t seed) {
  reservoir::ProbeAgeing a;
  a.ph_offset_per_day = offset_per_day;
  a.ph_slope_loss_pct_per_day = 0.3;
  a.ph_slope_floor_pct = 90.0;
  a.tds_gain_loss_pct_per_day = 0.2;
  a.spikes_per_day = 2.0;
  a.spike_ph = 0.3;
  a.spike_s = 10.0;
  a.seed = seed;
  return a;
}

constexpr double kNone = std::numeric_limits<double>::quiet_NaN();  // nothing to judge

double ph_doses(const RunResult& res) {
  return static_cast<double>(std::count_if(res.doses.begin(), res.doses.end(),
                                           [](const DoseRecord& d) { return d.pump != core::Pump::ab_mix; }));
}

const StartSpec kGrowStart{6.0, 1200.0, "grow"};

}  // namespace

std::vector<RunSpec> default_grows(double days) {
  const double g = days;  // the crop grows over the whole grow
  std::vector<GrowDef> defs = {
      // First: the one plotted (--svg), drift from the crop and the water at once.
      {"tomato, nitrate, hard water", crop(kTomatoL, 12, 1.0, g), 4.0},
      {"lettuce, nitrate, soft water", crop(kLettuceL, 4, 0.8, g), 0.5},
      {"lettuce, nitrate, hard water", crop(kLettuceL, 4, 0.8, g), 4.0},
      {"tomato, nitrate, no alkalinity, buffer x0.25", crop(kTomatoL, 12, 1.2, g), 0.0, 0.25},
      {"tomato, nitrate, buffer x4", crop(kTomatoL, 12, 1.2, g), 2.0, 4.0},
      {"lettuce, ammonium, soft water, buffer x0.25", crop(kLettuceL, -3, 1.0, g), 0.5, 0.25},
      {"tomato, ammonium, hard water", crop(kTomatoL, -15, 1.0, g), 4.0},
      {"tomato, ammonium, buffer x4", crop(kTomatoL, -8, 1.3, g), 1.0, 4.0},
      {"tomato, nitrate, ageing probe", crop(kTomatoL, 12, 1.0, g), 2.0},
      {"lettuce, nitrate, ageing probe, buffer x0.5", crop(kLettuceL, 4, 0.9, g), 2.0, 0.5},
      {"tomato, nitrate, hard water, 150 mL pH Down", crop(kTomatoL, 12, 1.0, g), 4.0},
      {"lettuce, nitrate, refill on day " + std::to_string(static_cast<int>(days / 2)), crop(kLettuceL, 4, 1.0, g),
       2.0},
  };
  std::vector<RunSpec> runs;
  std::uint64_t seed = 1;
  for (const auto& d : defs) {
    PlantSpec p = grow_plant(d);
    auto& gs = *p.grow;
    if (d.name.find("ageing probe") != std::string::npos)
      gs.params.probe = ageing(d.buffer_scale == 1.0 ? 0.007 : -0.01, seed);
    if (d.name.find("150 mL pH Down") != std::string::npos) gs.params.bottle_ml[core::index(core::Pump::ph_down)] = 150;
    if (d.name.find("refill") != std::string::npos)
      gs.refill = GrowSpec::Refill{std::floor(days / 2), {7.0, 500.0, "refill"}};
    runs.push_back({p, kGrowStart, seed++, std::nullopt});
  }
  return runs;
}

std::vector<RunSpec> regression_grows() {
  // Weeks 4-6 of a crop in three days: a grown crop (no growth), the
  // strongest drift of the default set either way, and a bottle that runs
  // dry on the first day or two.
  std::vector<RunSpec> runs;
  const std::vector<GrowDef> defs = {
      {"grown tomato, nitrate, hard water", crop(kTomatoL, 12, 1.0, 0), 4.0},
      {"grown tomato, ammonium, buffer x0.25", crop(kTomatoL, -8, 1.2, 0), 1.0, 0.25},
      {"grown tomato, nitrate, hard water, 30 mL pH Down", crop(kTomatoL, 12, 1.0, 0), 4.0},
  };
  std::uint64_t seed = 1;
  for (const auto& d : defs) {
    PlantSpec p = grow_plant(d);
    if (d.name.find("30 mL") != std::string::npos) p.grow->params.bottle_ml[core::index(core::Pump::ph_down)] = 30;
    runs.push_back({p, kGrowStart, seed++, std::nullopt});
  }
  return runs;
}

std::vector<GrowSummary> summarize_grows(const BenchResult& r) {
  std::vector<GrowSummary> out;
  for (std::size_t p = 0; p < r.policies.size(); ++p) {
    GrowSummary s;
    s.policy = r.policies[p];
    s.unavailable = r.unavailable[p];
    s.available = s.unavailable.empty();
    if (!s.available) {
      out.push_back(s);
      continue;
    }
    double judged = 0, ph_in = 0, tds_judged = 0, tds_in = 0, sq = 0;
    std::vector<double> doses_per_day, chemical;
    for (const auto& res : r.results[p]) {
      if (!res.grow) continue;
      const auto& g = *res.grow;
      ++s.grows;
      judged += g.judged_s;
      ph_in += g.ph_in_band_s;
      tds_judged += g.tds_judged_s;
      tds_in += g.tds_in_band_s;
      sq += g.ph_sq_dev_s;
      s.worst_excursion_ph = std::max(s.worst_excursion_ph, g.worst_excursion_ph);
      s.reversals += res.reversals;
      doses_per_day.push_back(ph_doses(res) / g.days);
      const double minimum = g.min_ph_up_ms + g.min_ph_down_ms;
      if (minimum > 0) chemical.push_back((g.ph_up_ms + g.ph_down_ms) / minimum);
      s.dry_bottles += static_cast<int>(g.bottle_alarm_latency_s.size());
      for (const double latency_s : g.bottle_alarm_latency_s)
        s.bottle_alarm_latency_h = std::isnan(s.bottle_alarm_latency_h)
                                       ? latency_s / 3600.0
                                       : std::max(s.bottle_alarm_latency_h, latency_s / 3600.0);
      s.false_alarms += g.false_alarms;
      s.level_high_alarms += g.level_high_alarms;
    }
    s.ph_in_band_pct = judged > 0 ? 100.0 * ph_in / judged : kNone;
    s.tds_in_band_pct = tds_judged > 0 ? 100.0 * tds_in / tds_judged : kNone;
    s.ph_sd = judged > 0 ? std::sqrt(sq / judged) : kNone;
    s.ph_doses_per_day = quantile(doses_per_day, 0.5);
    s.chemical_ratio = quantile(chemical, 0.5);
    out.push_back(s);
  }
  return out;
}

namespace {

std::string latency_text(double h, int decimals) {
  if (std::isinf(h)) return "never";
  return f(h, decimals);
}

}  // namespace

std::string grow_table_text(const std::vector<GrowSummary>& summaries) {
  std::ostringstream o;
  o << "| policy | grows | pH in band | TDS in band (where reachable) | pH SD about centre | worst excursion past band (pH)"
       " | reversals | pH doses/day (median) | pH chemical / minimum (median) | bottle dry -> alarm (h) | false alarms"
       " | overfilled (level_high) |\n";
  o << "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& s : summaries) {
    if (!s.available) {
      o << "| " << s.policy << " | unavailable: " << s.unavailable.substr(0, s.unavailable.find('\n'))
        << " ||||||||||\n";
      continue;
    }
    o << "| " << s.policy << " | " << s.grows << " | " << f(s.ph_in_band_pct, 2) << " % | "
      << f(s.tds_in_band_pct, 2) << " % | " << f(s.ph_sd, 3) << " | " << f(s.worst_excursion_ph, 2) << " | "
      << s.reversals << " | " << f(s.ph_doses_per_day, 1) << " | " << f(s.chemical_ratio, 2) << " | "
      << latency_text(s.bottle_alarm_latency_h, 1) << " | " << s.false_alarms << " | " << s.level_high_alarms
      << " |\n";
  }
  return o.str();
}

std::string grow_table_csv(const std::vector<GrowSummary>& summaries) {
  std::ostringstream o;
  o << "policy,grows,ph_in_band_pct,tds_in_band_pct,ph_sd,worst_excursion_ph,reversals,ph_doses_per_day,"
       "chemical_ratio,bottle_alarm_latency_h,false_alarms,level_high_alarms\n";
  for (const auto& s : summaries) {
    if (!s.available) continue;
    o << s.policy << "," << s.grows << "," << f(s.ph_in_band_pct, 3) << "," << f(s.tds_in_band_pct, 3) << ","
      << f(s.ph_sd, 4) << "," << f(s.worst_excursion_ph, 3) << "," << s.reversals << "," << f(s.ph_doses_per_day, 2)
      << "," << f(s.chemical_ratio, 3) << "," << latency_text(s.bottle_alarm_latency_h, 2) << "," << s.false_alarms
      << "," << s.level_high_alarms << "\n";
  }
  return o.str();
}

std::string grow_by_run(const BenchResult& r) {
  std::ostringstream o;
  policy_columns(o, r, "| grow |", 1);
  for (std::size_t i = 0; i < r.runs.size(); ++i) {
    o << "| " << r.runs[i].plant.name << " |";
    for (std::size_t p = 0; p < r.policies.size(); ++p) {
      if (!r.unavailable[p].empty()) continue;
      const auto& res = r.results[p][i];
      if (!res.grow) {
        o << " - |";
        continue;
      }
      const auto& g = *res.grow;
      o << " " << f(100.0 * g.ph_in_band_s / g.judged_s, 1) << " % / " << f(g.worst_excursion_ph, 2) << " / "
        << f(ph_doses(res) / g.days, 1) << " / " << f(std::sqrt(g.ph_sq_dev_s / g.judged_s), 3) << " / "
        << res.reversals;
      // Each false alarm's code once, with how often it came.
      std::map<std::string, int> codes;
      for (const auto& code : g.false_alarm_codes) ++codes[code];
      for (const auto& [code, n] : codes) o << " " << code << (n > 1 ? " x" + std::to_string(n) : "");
      if (g.level_high_alarms > 0) o << " (overfilled: level_high x" << g.level_high_alarms << ")";
      o << " |";
    }
    o << "\n";
  }
  return o.str();
}

std::string grow_svg(const BenchResult& r, std::size_t policy, std::size_t run, const core::Band& band) {
  const auto& res = r.results[policy][run];
  svg::Document doc(1000, 640);
  if (!res.grow) return doc.str();
  const auto& g = *res.grow;
  const double days = std::max(g.days, 1e-9);
  double ph_lo = band.ph_min - 0.5, ph_hi = band.ph_max + 0.5;
  double tds_lo = 0, tds_hi = band.tds_max_ppm * 1.3;
  for (const auto& pt : g.trace) {
    ph_lo = std::min(ph_lo, pt.ph);
    ph_hi = std::max(ph_hi, pt.ph);
    tds_hi = std::max(tds_hi, pt.tds_ppm * 1.05);
  }
  const svg::Color band_fill{205, 232, 205};
  svg::Plot ph(doc, 80, 50, 860, 230, {0, days}, {ph_lo, ph_hi});
  ph.cell(0, band.ph_min, days, band.ph_max, band_fill);
  ph.axes("day", "pH (bulk)", 10, 6);
  ph.title(r.policies[policy] + ": " + r.runs[run].plant.name);
  svg::Plot tds(doc, 80, 340, 860, 220, {0, days}, {tds_lo, tds_hi});
  tds.cell(0, band.tds_min_ppm, days, band.tds_max_ppm, band_fill);
  tds.axes("day", "TDS (ppm, bulk)", 10, 6);
  // Every third point (30 min) and the last: 30 days is then about a point
  // per 0.6 px, and the file a third of the size.
  std::vector<svg::XY> ph_line, tds_line;
  for (std::size_t i = 0; i < g.trace.size(); ++i) {
    if (i % 3 != 0 && i + 1 != g.trace.size()) continue;
    const auto& pt = g.trace[i];
    ph_line.emplace_back(pt.t_s / reservoir::kSecondsPerDay, pt.ph);
    tds_line.emplace_back(pt.t_s / reservoir::kSecondsPerDay, pt.tds_ppm);
  }
  ph.polyline(ph_line, svg::category(0), 1.5);
  tds.polyline(tds_line, svg::category(1), 1.5);
  doc.text(80, 630,
           "band shaded; the well-mixed bulk every 30 min; " + f(ph_doses(res), 0) + " pH doses, " +
               std::to_string(res.reversals) + " reversals, pH in band " +
               f(100.0 * g.ph_in_band_s / std::max(g.judged_s, 1e-9), 2) + " %",
           {11, svg::Anchor::start, 0, svg::kGrey});
  return doc.str();
}

}  // namespace hydro::bench
