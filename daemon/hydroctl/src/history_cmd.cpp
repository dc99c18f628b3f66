// `hydroctl history`: the daemon's records as a table, CSV, JSON or an SVG
// plot (history_plot.cpp), through the running hydrod or straight from a
// copied database file (--db) with the same output.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

#include "commands.hpp"
#include "history_plot.hpp"
#include "hydro/common/limits.hpp"
#include "hydro/common/time_text.hpp"
#include "hydro/config/hydrod.hpp"
#include "hydro/history/read.hpp"

namespace hydro::cli {

using nlohmann::json;

namespace {

using history::HistoryQuery;

// The columns of each kind's CSV: a JSON pointer into the row per column.
struct Column {
  const char* name;
  const char* pointer;
};
const std::vector<Column>& csv_columns(const std::string& kind) {
  static const std::map<std::string, std::vector<Column>> kColumns = {
      {"readings",
       {{"time", "/time"},
        {"ph", "/ph"},
        {"tds_ppm", "/tds_ppm"},
        {"ec_ms_cm", "/ec_ms_cm"},
        {"temperature_c", "/temperature_c"},
        {"volume_l", "/volume_l"},
        {"ph_adc", "/raw/ph_adc"},
        {"tds_adc", "/raw/tds_adc"},
        {"temp_adc", "/raw/temp_adc"},
        {"echo_us", "/raw/echo_us"},
        {"samples", "/n"},
        {"faults", "/faults"}}},
      {"doses",
       {{"id", "/id"},
        {"created_at", "/created_at"},
        {"pump", "/pump"},
        {"pulse_ms", "/pulse_ms"},
        {"volume_ml", "/volume_ml"},
        {"state", "/state"},
        {"sent_at", "/sent_at"},
        {"finished_at", "/finished_at"},
        {"reason", "/reason"},
        {"error", "/error"}}},
      {"cycles", {{"time", "/time"}, {"from", "/from"}, {"to", "/to"}, {"detail", "/detail"}}},
      {"alarms",
       {{"id", "/id"},
        {"code", "/code"},
        {"raised_at", "/raised_at"},
        {"cleared_at", "/cleared_at"},
        {"acked_at", "/acked_at"},
        {"acked_by", "/acked_by"},
        {"message", "/message"},
        {"cleared_reason", "/cleared_reason"}}},
      {"fills",
       {{"id", "/id"},
        {"started_at", "/started_at"},
        {"finished_at", "/finished_at"},
        {"start_volume_l", "/start_volume_l"},
        {"end_volume_l", "/end_volume_l"},
        {"outcome", "/outcome"},
        {"reason", "/reason"}}},
      {"events", {{"seq", "/seq"}, {"time", "/time"}, {"type", "/type"}, {"event", ""}}},
  };
  return kColumns.at(kind);
}

std::string csv_cell(const json& v) {
  std::string s;
  if (v.is_null()) return "";
  if (v.is_string()) {
    s = v.get<std::string>();
  } else if (v.is_array() &&
             std::all_of(v.begin(), v.end(), [](const json& e) { return e.is_string(); })) {
    for (const auto& e : v) s += (s.empty() ? "" : ";") + e.get<std::string>();
  } else {
    s = v.dump();
  }
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

void write_csv(const std::string& kind, const json& rows, std::ostream& o) {
  const auto& cols = csv_columns(kind);
  for (std::size_t i = 0; i < cols.size(); ++i) o << (i ? "," : "") << cols[i].name;
  o << "\r\n";  // RFC 4180
  for (const auto& row : rows) {
    for (std::size_t i = 0; i < cols.size(); ++i) {
      const json::json_pointer ptr(cols[i].pointer);
      o << (i ? "," : "") << csv_cell(row.contains(ptr) ? row.at(ptr) : json());
    }
    o << "\r\n";
  }
}

std::string fixed(const json& v, int decimals) {
  if (!v.is_number()) return "-";
  std::ostringstream o;
  o << std::fixed << std::setprecision(decimals) << v.get<double>();
  return o.str();
}

void write_text(const json& r, std::ostream& o) {
  o << "history " << show_time(r["since"]) << " .. " << show_time(r["until"]) << '\n';
  if (r.contains("readings")) {
    o << "\nreadings (" << r["readings"].size() << ")\n";
    o << std::left << std::setw(21) << "TIME" << std::right << std::setw(6) << "pH" << std::setw(9)
      << "TDS ppm" << std::setw(7) << "EC" << std::setw(7) << "\u00b0C" << std::setw(7) << "L"
      << "  FAULTS\n";
    for (const auto& x : r["readings"]) {
      o << std::left << std::setw(21) << show_time(x["time"]) << std::right << std::setw(6)
        << fixed(x["ph"], 2) << std::setw(9) << fixed(x["tds_ppm"], 0) << std::setw(7)
        << fixed(x.value("ec_ms_cm", json()), 2) << std::setw(7) << fixed(x["temperature_c"], 1)
        << std::setw(7) << fixed(x["volume_l"], 1) << "  "
        << csv_cell(x.value("faults", json::array())) << '\n';
    }
  }
  if (r.contains("doses")) {
    o << "\ndoses (" << r["doses"].size() << ")\n";
    for (const auto& d : r["doses"]) {
      o << "  " << show_time(d["created_at"]) << "  #" << d["id"].dump() << ' ' << std::left
        << std::setw(8) << d.value("pump", "?") << std::right << std::setw(7)
        << fixed(d["pulse_ms"], 0) << " ms " << std::setw(7) << fixed(d["volume_ml"], 2) << " ml  "
        << std::left << std::setw(12) << d.value("state", "?") << d.value("reason", "")
        << (d["error"].is_string() ? " (" + d["error"].get<std::string>() + ")" : "") << '\n';
    }
  }
  if (r.contains("cycles")) {
    o << "\ncycle steps (" << r["cycles"].size() << ")\n";
    for (const auto& c : r["cycles"]) {
      o << "  " << show_time(c["time"]) << "  " << c.value("from", "?") << " -> "
        << c.value("to", "?") << "  " << c.value("detail", "") << '\n';
    }
  }
  if (r.contains("alarms")) {
    o << "\nalarms (" << r["alarms"].size() << ")\n";
    for (const auto& a : r["alarms"]) {
      o << "  " << show_time(a["raised_at"]) << "  #" << a["id"].dump() << ' '
        << a.value("code", "?") << ": " << a.value("message", "");
      if (a["cleared_at"].is_string()) o << " (cleared " << show_time(a["cleared_at"]) << ")";
      if (a["acked_at"].is_string()) o << " (acked " << show_time(a["acked_at"]) << ")";
      o << '\n';
    }
  }
  if (r.contains("fills")) {
    o << "\nfills (" << r["fills"].size() << ")\n";
    for (const auto& f : r["fills"]) {
      o << "  " << show_time(f["started_at"]) << "  " << fixed(f["start_volume_l"], 1) << " L -> "
        << fixed(f["end_volume_l"], 1) << " L  " << f.value("outcome", "?") << '\n';
    }
  }
  if (r.contains("events")) o << "\nevents: " << r["events"].size() << " (see --json)\n";
  for (const auto& k : r.value("truncated", json::array())) {
    o << "\nnote: more " << k.get<std::string>()
      << " than --limit in this range; only the newest are shown\n";
  }
}

std::vector<std::string> split_kinds(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  for (std::string k; std::getline(ss, k, ',');) {
    if (std::find(std::begin(history::kKinds), std::end(history::kKinds), k) ==
        std::end(history::kKinds)) {
      std::string expected;
      for (const char* kind : history::kKinds)
        expected += (expected.empty() ? "" : ", ") + std::string(kind);
      throw UsageError("unknown kind '" + k + "' (expected " + expected + ")");
    }
    if (std::find(out.begin(), out.end(), k) == out.end()) out.push_back(k);
  }
  if (out.empty()) throw UsageError("--kinds needs at least one kind");
  return out;
}

// hydrod answers a big range in pages (docs/socket.md, "next"); this
// follows them and returns the rows of every page as one result.
json fetch_history(const std::function<json(const json&)>& ask, const json& request) {
  json result = ask(request);
  json next = result.value("next", json());
  while (next.is_object()) {
    json page = ask(next);
    for (auto& [key, rows] : page.items()) {
      if (key == "truncated" || !rows.is_array()) continue;
      auto& into = result[key];
      if (!into.is_array()) into = json::array();
      for (auto& row : rows) into.push_back(std::move(row));
    }
    for (const auto& kind : page.value("truncated", json::array()))
      if (std::find(result["truncated"].begin(), result["truncated"].end(), kind) ==
          result["truncated"].end())
        result["truncated"].push_back(kind);
    next = page.value("next", json());
  }
  result.erase("next");
  return result;
}

}  // namespace

namespace {

// Where hydrod reads its config (systemd/hydrod.service).
constexpr const char* kDefaultConfigFile = "/etc/hydroctl/hydroctl.json";

PlotBand plot_band(const json& b, const std::string& source) {
  return {b.at("ph_min").get<double>(), b.at("ph_max").get<double>(),
          b.at("tds_min_ppm").get<double>(), b.at("tds_max_ppm").get<double>(), source};
}

// The band hydrod's status reports: the same rule hydrod applies (the
// operator's band when set, else the config's), from the same two places. A
// database does not hold the config's band, and the config file is the one
// hydrod reads it from.
std::optional<PlotBand> band_from_files(history::HistoryReader& db,
                                        const std::optional<std::string>& config_arg) {
  if (const auto state = db.load_state(history::kCoreStateKey)) {
    const json& b = state->value("band", json());
    if (b.is_object()) return plot_band(b, "operator");
  }
  const std::string file = config_arg.value_or(kDefaultConfigFile);
  if (!config_arg && ::access(file.c_str(), R_OK) != 0) return std::nullopt;
  config::Issues issues;
  const auto cfg = app::parse_config_file(file, issues);
  if (!cfg) {
    throw std::runtime_error(file + ": " + std::to_string(issues.errors().size()) +
                             " config error(s), the first: " + issues.errors().front().str() +
                             " (hydroctl config check " + file + " lists them)");
  }
  const auto& b = cfg->controller.control.band;
  return PlotBand{b.ph_min, b.ph_max, b.tds_min_ppm, b.tds_max_ppm, "config"};
}

std::optional<PlotBand> band_from_status(Context& ctx) {
  const json status = call(ctx, {{"cmd", "status"}});
  const json& b = status.value("band", json());
  if (!b.is_object()) return std::nullopt;
  return plot_band(b, b.value("source", "config"));
}

struct HistoryArgs {
  // As given.
  std::string since_text = "24h", until_text = "now";
  std::optional<std::string> kinds_arg, limit_arg, bucket_arg;
  // Resolved.
  std::int64_t since = 0, until = 0;
  std::vector<std::string> kinds;
  bool csv = false, as_json = false;
  std::optional<std::string> svg_file, db_file, config_file;
  json request;
};

// The options' rows, writing into `h`.
options::Parser history_parser(HistoryArgs& h) {
  auto cli = command_parser(
      "history [--since T] [--until T] [--kinds K,...] [--limit N]\n"
      "                        [--bucket SECONDS] [--csv | --json | --svg FILE]\n"
      "                        [--db FILE [--config FILE]]",
      "What hydrod recorded: readings, doses, cycle steps, alarms, fills, events.");
  cli.value("--since", "T",
            "start (default 24h): 90s, 30m, 2h, 3d, 1w ago, 'now',\n"
            "@UNIX_SECONDS, or ISO 2024-05-01[T10:00[:00]] in local time\n"
            "(append Z or +02:00 for another zone)",
            h.since_text);
  cli.value("--until", "T", "end (default now), same forms", h.until_text);
  cli.value("--kinds", "K,...",
            "readings,doses,cycles,alarms,fills,events (default: all;\n"
            "with --csv: one kind, default readings)",
            h.kinds_arg);
  cli.value("--limit", "N", "at most N rows per kind, the newest (default 10000)", h.limit_arg);
  cli.value("--bucket", "SECONDS", "average readings over buckets of this length", h.bucket_arg);
  cli.flag("--csv", "one kind as CSV (for a spreadsheet)", h.csv);
  cli.flag("--json", "the daemon's reply as is (docs/socket.md)", h.as_json);
  cli.value("--svg", "FILE",
            "plot pH, TDS and volume over time (local time) with the\n"
            "band shaded and the doses marked; long ranges are\n"
            "averaged to about 1500 points",
            h.svg_file);
  cli.value("--db", "FILE",
            "read a history database file (e.g. a copy of\n"
            "/var/lib/hydroctl/history.sqlite) instead of asking hydrod;\n"
            "the output is the same. The file is opened read-only.",
            h.db_file);
  cli.value("--config", "FILE",
            "with --db --svg: the hydrod config whose band to shade\n"
            "(default /etc/hydroctl/hydroctl.json when readable); a band\n"
            "set with set_band is in the database and wins, as in hydrod",
            h.config_file);
  return cli;
}

// Checks the options together and builds the request.
void resolve(HistoryArgs& h, std::int64_t now) {
  const auto time_opt = [&](const char* name, const std::string& text) {
    std::string why;
    const auto t = parse_time_arg(text, now, &why);
    if (!t) {
      throw UsageError(std::string(name) + " '" + text + "' is not a time: " +
                       (why.empty() ? "try 2h, 3d, 2024-05-01T10:00 or @1714557600" : why));
    }
    // hydrod's own bound (history::parse_history_query), so what passes here
    // is not refused there.
    if (*t < 0 || *t > limits::kMaxHistoryTimeS * 1000)
      throw UsageError(std::string(name) + " '" + text + "' is outside the history's range (" +
                       time_text::iso8601_utc(0) + " .. " +
                       time_text::iso8601_utc(limits::kMaxHistoryTimeS * 1000) + ")");
    return *t;
  };
  h.since = time_opt("--since", h.since_text);
  h.until = time_opt("--until", h.until_text);
  if (h.since > h.until) throw UsageError("--since is after --until");
  if (int(h.csv) + int(h.as_json) + int(h.svg_file.has_value()) > 1) {
    throw UsageError("give at most one of --csv, --json, --svg");
  }
  if (h.config_file && !h.db_file) {
    throw UsageError("--config goes with --db (through hydrod, the band comes from its status)");
  }

  if (h.kinds_arg) {
    h.kinds = split_kinds(*h.kinds_arg);
  } else if (h.csv) {
    h.kinds = {"readings"};
  } else if (h.svg_file) {
    h.kinds = {"readings", "doses"};
  }
  if (h.csv && h.kinds.size() != 1) throw UsageError("--csv writes one kind; pick it with --kinds");

  h.request = {{"cmd", "history"},
               {"since_s", static_cast<double>(h.since) / 1000.0},
               {"until_s", static_cast<double>(h.until) / 1000.0}};
  if (!h.kinds.empty()) h.request["kinds"] = h.kinds;
  if (h.limit_arg) {
    const double l = parse_number(*h.limit_arg, "--limit");
    constexpr auto kMax = static_cast<double>(HistoryQuery::kMaxLimit);
    if (l < 1 || l > kMax || l != std::floor(l))
      throw UsageError("--limit must be an integer in 1.." +
                       std::to_string(HistoryQuery::kMaxLimit));
    h.request["limit"] = static_cast<std::int64_t>(l);
  }
  if (h.bucket_arg) {
    const double b = parse_number(*h.bucket_arg, "--bucket");
    if (b < 1 || b > HistoryQuery::kMaxBucketS)
      throw UsageError("--bucket must be 1.." +
                       std::to_string(std::lround(HistoryQuery::kMaxBucketS)) + " seconds");
    h.request["bucket_s"] = b;
  } else if (h.svg_file) {
    // About 1500 points across the plot: more would not be visible.
    const double b = std::floor(static_cast<double>(h.until - h.since) / 1000.0 / 1500.0);
    if (b >= 1) h.request["bucket_s"] = b;
  }
}

}  // namespace

int cmd_history(const Args& args, Context& ctx) {
  const std::int64_t now = ctx.now_ms();
  HistoryArgs h;
  auto cli = history_parser(h);
  if (!parse_args(cli, args, ctx)) return kOk;
  resolve(h, now);
  std::unique_ptr<history::HistoryReader> db;
  if (h.db_file) db = std::make_unique<history::HistoryReader>(*h.db_file);
  // The same request either way: to hydrod, or to the query code it runs.
  const auto ask = [&](const json& request) -> json {
    if (!db) return call(ctx, request);
    try {
      return db->query(history::parse_history_query(request, now));
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(e.what());
    }
  };
  const json r = fetch_history(ask, h.request);
  if (h.as_json) {
    ctx.out << r.dump(2) << '\n';
  } else if (h.csv) {
    write_csv(h.kinds[0], r.value(h.kinds[0], json::array()), ctx.out);
  } else if (h.svg_file) {
    const auto band = db ? band_from_files(*db, h.config_file) : band_from_status(ctx);
    std::ofstream f(*h.svg_file, std::ios::binary | std::ios::trunc);
    f << history_svg(r, band, h.since, h.until);
    f.close();
    if (!f) throw std::runtime_error(*h.svg_file + ": cannot write the plot");
    ctx.out << "wrote " << *h.svg_file << " (" << r.value("readings", json::array()).size()
            << " readings, " << r.value("doses", json::array()).size() << " doses)\n";
  } else {
    write_text(r, ctx.out);
  }
  return kOk;
}

}  // namespace hydro::cli
