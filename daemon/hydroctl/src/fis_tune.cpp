// `hydroctl fis tune --history DB [--config FILE] [--out FILE]`: the edge of
// tune_fit.hpp. Reads the doses and readings of a hydrod history file
// (read-only, hydro::history_read) and the grower's config, fits the plant,
// re-fits the FIS's pH output breakpoints on it, prints before/after figures
// and writes the tuned config. docs/fis.md, "hydroctl fis tune".
#include "fis_tune.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <ostream>

#include "hydro/common/config_reader.hpp"
#include "hydro/config/hydrod.hpp"
#include "hydro/history/read.hpp"
#include "hydro/history/time.hpp"
#include "tune_fit.hpp"

namespace hydro::tune {

namespace {

using nlohmann::json;

constexpr const char* kDefaultConfig = "/etc/hydroctl/hydroctl.json";

std::string num(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

std::int64_t ms_of(const json& row, const char* key) {
  const auto& v = row.value(key, json());
  if (!v.is_string()) return 0;
  return history::parse_iso8601_utc(v.get<std::string>()).value_or(0);
}
std::optional<double> opt(const json& row, const char* key) {
  const auto it = row.find(key);
  if (it == row.end() || !it->is_number()) return std::nullopt;
  return it->get<double>();
}

// Every reading and dose of the file, oldest first.
std::pair<std::vector<Reading>, std::vector<Dose>> read_history(const std::string& path) {
  history::HistoryReader db(path);
  history::HistoryQuery q;
  q.since_ms = 0;
  q.until_ms = std::numeric_limits<std::int64_t>::max() / 2;
  q.kinds = {"readings", "doses"};
  q.limit = q.page_rows = history::HistoryQuery::kMaxLimit;
  const json r = db.query(q);
  std::vector<Reading> readings;
  for (const auto& row : r.value("readings", json::array()))
    readings.push_back({ms_of(row, "time"), opt(row, "ph"), opt(row, "tds_ppm"), opt(row, "volume_l")});
  std::vector<Dose> doses;
  for (const auto& row : r.value("doses", json::array()))
    doses.push_back({row.value("pump", ""), row.value("pulse_ms", 0), row.value("state", "") == "done",
                     ms_of(row, "created_at"), ms_of(row, "finished_at")});
  const auto by_time = [](const auto& a, const auto& b) { return a.t_ms < b.t_ms; };
  std::sort(readings.begin(), readings.end(), by_time);
  std::sort(doses.begin(), doses.end(), [](const Dose& a, const Dose& b) { return a.created_ms < b.created_ms; });
  return {std::move(readings), std::move(doses)};
}

void print_figures(std::ostream& out, const char* label, const Figures& f) {
  out << "  " << label << ": in band " << f.in_band << "/" << f.runs << ", cycles to band " << f.cycles_total
      << " (max " << f.cycles_max << "), runs with a reversal " << f.reversal_runs << ", runs crossing the band "
      << f.overshoot_runs << " (worst " << num(f.overshoot_max_ph, 2) << " pH)\n";
}

std::string knots_text(const std::vector<double>& k) {
  std::string s;
  for (const double x : k) s += (s.empty() ? "" : ", ") + num(x, 0);
  return s;
}

void report(std::ostream& out, const std::string& db, std::size_t cycles, const FittedPlant& p,
            const TuneResult& r) {
  const auto& s = p.strengths;
  out << db << ": " << cycles << " dose cycles with settled readings (" << p.ph_up_cycles << " pH Up, "
      << p.ph_down_cycles << " pH Down, " << p.ab_cycles << " AB mix)\n"
      << "fitted plant (x the Table II reservoir): buffers " << num(s.buffer_scale, 2) << ", pH Up "
      << (p.ph_up_cycles ? num(s.ph_up_strength, 2) : "1 (no dose)") << ", pH Down "
      << (p.ph_down_cycles ? num(s.ph_down_strength, 2) : "1 (no dose)") << ", AB "
      << (p.ab_cycles ? num(s.ab_strength, 2) : "1 (no dose)") << ", " << num(p.volume_l, 1)
      << " L; residuals " << num(p.rms_ph, 3) << " pH, " << num(p.rms_tds_ppm, 1) << " ppm rms\n";
  for (const auto& o : r.outputs)
    out << o.output << " breakpoints: " << knots_text(o.knots_before) << " -> "
        << (o.tuned ? knots_text(o.knots_after) : "unchanged (no dose of this bottle in the history)") << " ms\n";
  out << "plain FIS (control.adaptive false) on the fitted plant, pH " << "starts 3-11 at the band's TDS:\n";
  print_figures(out, "before", r.before);
  print_figures(out, "after ", r.after);
}

}  // namespace

int fis_tune(const TuneArgs& a, std::ostream& out, std::ostream& err) {
  const std::string config_file = a.config.value_or(kDefaultConfig);
  config::Issues issues;
  const auto cfg = app::parse_config_file(config_file, issues);
  if (!cfg) {
    for (const auto& e : issues.errors()) err << config_file << ": " << e.str() << '\n';
    if (!a.config) err << "(give the config the history was recorded with: --config FILE)\n";
    return 1;
  }
  try {
    json root = config::load_json_file(config_file);
    const json fis_json = root.contains("fis") ? root["fis"] : fis::default_fis_json();
    const auto [readings, doses] = read_history(a.history);
    const auto obs = observations(readings, doses, cfg->controller.control.mix_s, cfg->controller.level.target_l);
    const FittedPlant plant = fit_plant(obs);
    const TuneResult r = tune_fis(*cfg, fis_json, plant);
    report(out, a.history, obs.size(), plant, r);
    if (!a.out) {
      out << "not written (no --out FILE)\n";
      return 0;
    }
    root["fis"] = r.fis;
    // The figures are the plain FIS's: the adaptive layer would reshape its doses.
    root["control"]["adaptive"] = false;
    std::ofstream f(*a.out, std::ios::binary | std::ios::trunc);
    f << root.dump(2) << '\n';
    f.close();
    if (!f) {
      err << *a.out << ": cannot write the config\n";
      return 1;
    }
    out << "wrote " << *a.out << " (control.adaptive false; check it with: hydroctl config check " << *a.out
        << ")\n";
    return 0;
  } catch (const history::HistoryError& e) {
    err << e.what() << '\n';
  } catch (const TuneError& e) {
    err << a.history << ": " << e.what() << '\n';
  } catch (const std::runtime_error& e) {
    err << e.what() << '\n';
  }
  return 1;
}

}  // namespace hydro::tune
