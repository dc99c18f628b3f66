// Figures per policy, as a table (Markdown, for stdout and docs), CSV and SVG.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "format.hpp"
#include "hydro/bench/bench.hpp"
#include "hydro/common/svg.hpp"

namespace hydro::bench {

namespace {

std::string table2_text(const std::vector<std::optional<int>>& cycles) {
  std::string out;
  for (const auto& c : cycles) out += (out.empty() ? "" : ",") + (c ? std::to_string(*c) : std::string("-"));
  return out;
}

std::string paper_steps_text() {
  std::string out;
  for (const auto& e : paper_experiments()) out += (out.empty() ? "" : ",") + std::to_string(e.steps);
  return out;
}

}  // namespace

std::vector<Summary> summarize(const BenchResult& r) {
  std::vector<Summary> out;
  const auto experiments = paper_experiments();
  for (std::size_t p = 0; p < r.policies.size(); ++p) {
    Summary s;
    s.policy = r.policies[p];
    s.unavailable = r.unavailable[p];
    s.available = s.unavailable.empty();
    s.table2_cycles.assign(experiments.size(), std::nullopt);
    s.table2_refill_cycles.assign(experiments.size(), std::nullopt);
    if (!s.available) {
      out.push_back(s);
      continue;
    }
    std::vector<double> cycles, ph_ratio, ab_ratio;
    int reached = 0, end = 0, oracle = 0, reversal = 0, overshoot = 0;
    for (std::size_t i = 0; i < r.runs.size(); ++i) {
      const auto& res = r.results[p][i];
      const auto& run = r.runs[i];
      auto& table2 = run.previous_tank ? s.table2_refill_cycles : s.table2_cycles;
      for (std::size_t e = 0; e < experiments.size(); ++e)
        if (run.plant.name == "calibrated" && run.start.label == experiments[e].start.label)
          table2[e] = res.cycles_to_band;
      if (run.previous_tank) continue;  // not a headline run: something was learned before it
      ++s.runs;
      if (res.cycles_to_band) {
        ++reached;
        cycles.push_back(*res.cycles_to_band);
        s.cycles_max = std::max(s.cycles_max, *res.cycles_to_band);
        if (*res.cycles_to_band <= res.oracle_cycles + 1) ++oracle;
      }
      end += res.in_band_end ? 1 : 0;
      reversal += res.reversals > 0 ? 1 : 0;
      overshoot += res.overshoot_ph > 0.0 ? 1 : 0;
      s.overshoot_max_ph = std::max(s.overshoot_max_ph, res.overshoot_ph);
      if (res.min_ph_ms > 0) ph_ratio.push_back(res.ph_ms / res.min_ph_ms);
      if (res.min_ab_ms > 0) ab_ratio.push_back(res.ab_ms / res.min_ab_ms);
    }
    s.reached_pct = pct(reached, s.runs);
    s.in_band_end_pct = pct(end, s.runs);
    s.cycles_median = quantile(cycles, 0.5);
    s.cycles_p90 = quantile(cycles, 0.9);
    s.within_oracle_plus1_pct = pct(oracle, s.runs);
    s.reversal_runs_pct = pct(reversal, s.runs);
    s.overshoot_runs_pct = pct(overshoot, s.runs);
    s.ph_chem_ratio_median = quantile(ph_ratio, 0.5);
    s.ab_chem_ratio_median = quantile(ab_ratio, 0.5);
    out.push_back(s);
  }
  return out;
}

std::string table_text(const std::vector<Summary>& summaries) {
  std::ostringstream o;
  o << "| policy | runs | reached band | in band at 2 h | cycles to band: median / p90 / max | cycles <= oracle+1"
       " | runs with a reversal | runs with overshoot | worst overshoot (pH) | pH chemical / minimum (median)"
       " | AB / minimum (median) | Table II cycles (paper "
    << paper_steps_text() << ") | Table II after a refill |\n";
  o << "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& s : summaries) {
    if (!s.available) {
      o << "| " << s.policy << " | unavailable: " << s.unavailable.substr(0, s.unavailable.find('\n'))
        << " ||||||||||||\n";
      continue;
    }
    o << "| " << s.policy << " | " << s.runs << " | " << f(s.reached_pct, 1) << " % | " << f(s.in_band_end_pct, 1)
      << " % | " << f(s.cycles_median, 0) << " / " << f(s.cycles_p90, 0) << " / " << s.cycles_max << " | "
      << f(s.within_oracle_plus1_pct, 1) << " % | " << f(s.reversal_runs_pct, 1) << " % | "
      << f(s.overshoot_runs_pct, 1) << " % | " << f(s.overshoot_max_ph, 2) << " | " << f(s.ph_chem_ratio_median, 2)
      << " | " << f(s.ab_chem_ratio_median, 2) << " | " << table2_text(s.table2_cycles) << " | " << table2_text(s.table2_refill_cycles) << " |\n";
  }
  return o.str();
}

std::string table_csv(const std::vector<Summary>& summaries) {
  std::ostringstream o;
  o << "policy,available,runs,reached_pct,in_band_end_pct,cycles_median,cycles_p90,cycles_max,"
       "within_oracle_plus1_pct,reversal_runs_pct,overshoot_runs_pct,overshoot_max_ph,ph_chem_ratio_median,"
       "ab_chem_ratio_median,table2_cycles,table2_refill_cycles\n";
  for (const auto& s : summaries) {
    o << s.policy << "," << (s.available ? 1 : 0) << "," << s.runs << "," << f(s.reached_pct, 2) << ","
      << f(s.in_band_end_pct, 2) << "," << f(s.cycles_median, 1) << "," << f(s.cycles_p90, 1) << "," << s.cycles_max
      << "," << f(s.within_oracle_plus1_pct, 2) << "," << f(s.reversal_runs_pct, 2) << ","
      << f(s.overshoot_runs_pct, 2) << "," << f(s.overshoot_max_ph, 3) << "," << f(s.ph_chem_ratio_median, 3) << ","
      << f(s.ab_chem_ratio_median, 3) << ",\"" << table2_text(s.table2_cycles) << "\",\"" << table2_text(s.table2_refill_cycles) << "\"\n";
  }
  return o.str();
}

std::string runs_csv(const BenchResult& r) {
  std::ostringstream o;
  o << "policy,plant,buffer_scale,ph_up_strength,ph_down_strength,ab_strength,volume_l,mix_tau_s,noise_mv,ph_offset,"
       "start,start_ph,start_tds_ppm,cycles_to_band,cycles,oracle_cycles,in_band_end,end_ph,"
       "end_tds_ppm,overshoot_ph,reversals,ph_ms,min_ph_ms,ab_ms,min_ab_ms,doses,alarms\n";
  for (std::size_t p = 0; p < r.policies.size(); ++p) {
    if (!r.unavailable[p].empty()) continue;
    for (std::size_t i = 0; i < r.runs.size(); ++i) {
      const auto& run = r.runs[i];
      const auto& res = r.results[p][i];
      std::string doses;
      for (const auto& d : res.doses)
        doses += (doses.empty() ? "" : " ") + std::string(core::to_string(d.pump)) + ":" +
                 std::to_string(d.pulse_ms) + "@" + f(d.ph_before, 2);
      std::string alarms;
      for (const auto& a : res.alarms) alarms += (alarms.empty() ? "" : " ") + a.substr(0, a.find(':'));
      const auto& pl = run.plant;
      o << r.policies[p] << ",\"" << pl.name << "\"," << f(pl.strengths.buffer_scale, 3) << ","
        << f(pl.strengths.ph_up_strength, 3) << "," << f(pl.strengths.ph_down_strength, 3) << ","
        << f(pl.strengths.ab_strength, 3) << "," << f(pl.volume_l, 2) << "," << f(pl.mix_tau_s, 1) << ","
        << f(pl.noise_mv, 1) << "," << f(pl.ph_offset, 3) << "," << run.start.label
        << (run.previous_tank ? " after a refill" : "") << "," << f(run.start.ph, 2) << ","
        << f(run.start.tds_ppm, 0) << "," << (res.cycles_to_band ? std::to_string(*res.cycles_to_band) : "") << ","
        << res.cycles << "," << res.oracle_cycles << "," << (res.in_band_end ? 1 : 0) << "," << f(res.end_ph, 2)
        << "," << f(res.end_tds_ppm, 0) << "," << f(res.overshoot_ph, 3) << "," << res.reversals << ","
        << f(res.ph_ms, 0) << "," << f(res.min_ph_ms, 0) << "," << f(res.ab_ms, 0) << "," << f(res.min_ab_ms, 0)
        << ",\"" << doses << "\"," << alarms << "\n";
    }
  }
  return o.str();
}

std::string table_by_plant(const BenchResult& r) {
  // Plants in the order of the set; the random ones as one group.
  std::vector<std::string> groups;
  auto group_of = [](const std::string& plant) { return plant.rfind("random", 0) == 0 ? "random" : plant; };
  for (const auto& run : r.runs)
    if (std::find(groups.begin(), groups.end(), group_of(run.plant.name)) == groups.end())
      groups.push_back(group_of(run.plant.name));
  std::ostringstream o;
  policy_columns(o, r, "| plant | runs |", 2);
  for (const auto& g : groups) {
    int n = 0;
    for (const auto& run : r.runs) n += group_of(run.plant.name) == g && !run.previous_tank ? 1 : 0;
    o << "| " << g << " | " << n << " |";
    for (std::size_t p = 0; p < r.policies.size(); ++p) {
      if (!r.unavailable[p].empty()) continue;
      int reached = 0, reversed = 0;
      for (std::size_t i = 0; i < r.runs.size(); ++i) {
        if (group_of(r.runs[i].plant.name) != g || r.runs[i].previous_tank) continue;
        reached += r.results[p][i].in_band_end ? 1 : 0;
        reversed += r.results[p][i].reversals > 0 ? 1 : 0;
      }
      o << " " << f(pct(reached, n), 0) << " / " << f(pct(reversed, n), 0) << " |";
    }
    o << "\n";
  }
  return o.str();
}

std::string svg(const BenchResult& r, const std::vector<Summary>& summaries) {
  constexpr int kMaxCycles = 20;
  constexpr double kMaxOvershoot = 3.0;
  svg::Document doc(1000, 480);
  svg::Plot cycles(doc, 70, 50, 380, 330, {0, kMaxCycles}, {0, 100});
  cycles.axes("dose cycles", "% of runs in band within N cycles", 10, 5);
  cycles.title("Cycles to band (pH and TDS, bulk)");
  svg::Plot over(doc, 560, 50, 380, 330, {0, kMaxOvershoot}, {0, 100});
  over.axes("overshoot past the band's far edge (pH)", "% of runs overshooting more", 6, 5);
  over.title("Overshoot");
  std::size_t shown = 0;
  for (std::size_t p = 0; p < r.policies.size(); ++p) {
    const double lx = 70 + 150 * static_cast<double>(p % 6);
    if (!summaries[p].available) {
      doc.text(lx, 437, r.policies[p] + ": unavailable", {12, svg::Anchor::start, 0, svg::kGrey});
      continue;
    }
    const auto colour = svg::category(shown);
    // The first drawn wide and every other one dashed, so identical curves
    // (shipped and adaptive are one policy) stay visible.
    const double width = shown == 0 ? 6.0 : 2.5;
    const bool dashed = shown % 2 == 1;
    std::vector<RunResult> res;  // the headline runs (nothing learned before)
    for (std::size_t i = 0; i < r.runs.size(); ++i)
      if (!r.runs[i].previous_tank) res.push_back(r.results[p][i]);
    const double n = static_cast<double>(res.size());
    std::vector<svg::XY> cdf, ccdf;
    for (int c = 0; c <= kMaxCycles; ++c) {
      const auto k = std::count_if(res.begin(), res.end(),
                                   [c](const RunResult& x) { return x.cycles_to_band && *x.cycles_to_band <= c; });
      const double y = 100.0 * static_cast<double>(k) / n;
      if (!cdf.empty()) cdf.emplace_back(c, cdf.back().second);  // a staircase: cycles are whole
      cdf.emplace_back(c, y);
    }
    for (double x = 0; x <= kMaxOvershoot + 1e-9; x += 0.02) {
      const auto k = std::count_if(res.begin(), res.end(), [x](const RunResult& v) { return v.overshoot_ph > x; });
      ccdf.emplace_back(x, 100.0 * static_cast<double>(k) / n);
    }
    cycles.polyline(cdf, colour, width, dashed);
    over.polyline(ccdf, colour, width, dashed);
    doc.rect(lx, 425, 14, 14, colour);
    doc.text(lx + 20, 437, r.policies[p]);
    ++shown;
  }
  doc.text(70, 468,
           std::to_string(summaries.empty() ? 0 : summaries.front().runs) + " runs per policy (control-bench plants x starts), 2 h each at the "
                                           "paper's timing",
           {11, svg::Anchor::start, 0, svg::kGrey});
  return doc.str();
}

}  // namespace hydro::bench
