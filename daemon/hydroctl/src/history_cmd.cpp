// `hydroctl history`: the daemon's records as a table, CSV, JSON or an SVG
// plot of pH, TDS and volume with the doses marked (like the paper's time
// response figures 11-13).
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "commands.hpp"
#include "hydro/common/svg.hpp"
#include "hydro/history/time.hpp"

namespace hydro::cli {

using nlohmann::json;

const char* const kHistoryHelp =
    "usage: hydroctl history [--since T] [--until T] [--kinds K,...] [--limit N]\n"
    "                        [--bucket SECONDS] [--csv | --json | --svg FILE]\n"
    "\n"
    "What hydrod recorded: readings, doses, cycle steps, alarms, fills, events.\n"
    "\n"
    "  --since T         start (default 24h): 90s, 30m, 2h, 3d, 1w ago, 'now',\n"
    "                    @UNIX_SECONDS, or ISO 2024-05-01[T10:00[:00]] in local time\n"
    "                    (append Z or +02:00 for another zone)\n"
    "  --until T         end (default now), same forms\n"
    "  --kinds K,...     readings,doses,cycles,alarms,fills,events (default: all;\n"
    "                    with --csv: one kind, default readings)\n"
    "  --limit N         at most N rows per kind, the newest (default 10000)\n"
    "  --bucket SECONDS  average readings over buckets of this length\n"
    "  --csv             one kind as CSV (for a spreadsheet)\n"
    "  --json            the daemon's reply as is (docs/socket.md)\n"
    "  --svg FILE        plot pH, TDS and volume over time with the doses marked;\n"
    "                    long ranges are averaged to about 1500 points\n";

namespace {

constexpr const char* kAllKinds[] = {"readings", "doses", "cycles", "alarms", "fills", "events"};

// The columns of each kind's CSV: a JSON pointer into the row per column.
struct Column {
  const char* name;
  const char* pointer;
};
const std::vector<Column>& csv_columns(const std::string& kind) {
  static const std::map<std::string, std::vector<Column>> kColumns = {
      {"readings",
       {{"time", "/time"}, {"ph", "/ph"}, {"tds_ppm", "/tds_ppm"},
        {"temperature_c", "/temperature_c"}, {"volume_l", "/volume_l"},
        {"ph_adc", "/raw/ph_adc"}, {"tds_adc", "/raw/tds_adc"}, {"temp_adc", "/raw/temp_adc"},
        {"echo_us", "/raw/echo_us"}, {"samples", "/n"}, {"faults", "/faults"}}},
      {"doses",
       {{"id", "/id"}, {"created_at", "/created_at"}, {"pump", "/pump"}, {"pulse_ms", "/pulse_ms"},
        {"volume_ml", "/volume_ml"}, {"state", "/state"}, {"sent_at", "/sent_at"},
        {"finished_at", "/finished_at"}, {"reason", "/reason"}, {"error", "/error"}}},
      {"cycles", {{"time", "/time"}, {"from", "/from"}, {"to", "/to"}, {"detail", "/detail"}}},
      {"alarms",
       {{"id", "/id"}, {"code", "/code"}, {"raised_at", "/raised_at"},
        {"cleared_at", "/cleared_at"}, {"acked_at", "/acked_at"}, {"acked_by", "/acked_by"},
        {"message", "/message"}, {"cleared_reason", "/cleared_reason"}}},
      {"fills",
       {{"id", "/id"}, {"started_at", "/started_at"}, {"finished_at", "/finished_at"},
        {"start_volume_l", "/start_volume_l"}, {"end_volume_l", "/end_volume_l"},
        {"outcome", "/outcome"}, {"reason", "/reason"}}},
      {"events", {{"seq", "/seq"}, {"time", "/time"}, {"type", "/type"}, {"event", ""}}},
  };
  return kColumns.at(kind);
}

std::string csv_cell(const json& v) {
  std::string s;
  if (v.is_null()) return "";
  if (v.is_string()) {
    s = v.get<std::string>();
  } else if (v.is_array() && std::all_of(v.begin(), v.end(), [](const json& e) { return e.is_string(); })) {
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
      << "TDS ppm" << std::setw(7) << "\u00b0C" << std::setw(7) << "L" << "  FAULTS\n";
    for (const auto& x : r["readings"]) {
      o << std::left << std::setw(21) << show_time(x["time"]) << std::right << std::setw(6)
        << fixed(x["ph"], 2) << std::setw(9) << fixed(x["tds_ppm"], 0) << std::setw(7)
        << fixed(x["temperature_c"], 1) << std::setw(7) << fixed(x["volume_l"], 1) << "  "
        << csv_cell(x.value("faults", json::array())) << '\n';
    }
  }
  if (r.contains("doses")) {
    o << "\ndoses (" << r["doses"].size() << ")\n";
    for (const auto& d : r["doses"]) {
      o << "  " << show_time(d["created_at"]) << "  #" << d["id"].dump() << ' ' << std::left
        << std::setw(8) << d.value("pump", "?") << std::right << std::setw(7)
        << fixed(d["pulse_ms"], 0) << " ms " << std::setw(7) << fixed(d["volume_ml"], 2)
        << " ml  " << std::left << std::setw(12) << d.value("state", "?")
        << d.value("reason", "") << (d["error"].is_string() ? " (" + d["error"].get<std::string>() + ")" : "")
        << '\n';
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

// ---------------------------------------------------------------- SVG

struct PumpStyle {
  const char* pump;
  const char* label;
  svg::Color color;
};
constexpr PumpStyle kPumpStyles[] = {
    {"ph_up", "pH Up", {214, 39, 40}},
    {"ph_down", "pH Down", {148, 103, 189}},
    {"ab_mix", "AB mix", {255, 127, 14}},
    {"water", "water", {31, 119, 180}},
};

struct Series {
  const char* key;
  const char* title;
  const char* unit;
  svg::Color color;
  svg::Range fallback;  // when there is no data
  double min_span;
  std::vector<const char*> pumps;  // doses marked on this panel
};

svg::Range y_range(const std::vector<double>& v, const Series& s) {
  if (v.empty()) return s.fallback;
  auto [lo, hi] = std::minmax_element(v.begin(), v.end());
  double a = *lo, b = *hi;
  if (b - a < s.min_span) {
    const double mid = (a + b) / 2;
    a = mid - s.min_span / 2;
    b = mid + s.min_span / 2;
  }
  const double pad = (b - a) * 0.08;
  a -= pad;
  b += pad;
  if (s.fallback.lo >= 0) a = std::max(a, 0.0);
  return {a, b};
}

std::string history_svg(const json& r, std::int64_t since_ms, std::int64_t until_ms) {
  const double span_s = static_cast<double>(until_ms - since_ms) / 1000.0;
  const bool hours = span_s > 3 * 3600;
  const double unit_s = hours ? 3600.0 : 60.0;
  const auto x_of = [&](const json& iso) -> std::optional<double> {
    if (!iso.is_string()) return std::nullopt;
    const auto ms = history::parse_iso8601_utc(iso.get<std::string>());
    if (!ms) return std::nullopt;
    return static_cast<double>(*ms - since_ms) / 1000.0 / unit_s;
  };
  const svg::Range xr{0, std::max(span_s / unit_s, 1e-3)};

  const std::vector<Series> series = {
      {"ph", "pH", "pH", {31, 119, 180}, {4, 8}, 0.5, {"ph_up", "ph_down"}},
      {"tds_ppm", "TDS", "TDS (ppm)", {44, 160, 44}, {0, 1500}, 50, {"ab_mix"}},
      {"volume_l", "Volume", "volume (L)", {23, 190, 207}, {0, 25}, 1, {"water"}},
  };
  constexpr double kWidth = 960, kLeft = 80, kPlotW = 800, kPanelH = 190, kGap = 62, kTop = 64;
  svg::Document doc(kWidth, kTop + 3 * (kPanelH + kGap) + 10);
  doc.rect(0, 0, doc.width(), doc.height(), svg::kWhite);
  doc.text(kWidth / 2, 26,
           "hydrod history " + show_time(r["since"]) + " .. " + show_time(r["until"]),
           {.size = 16, .anchor = svg::Anchor::middle, .bold = true});
  const std::string x_label = std::string(hours ? "hours" : "minutes") + " since " +
                              local_datetime(since_ms) + " (local time)";
  doc.text(kWidth / 2, 46, "doses marked by pump; gaps are missing or faulty readings",
           {.size = 11, .anchor = svg::Anchor::middle, .color = svg::kGrey});

  const json& readings = r.contains("readings") ? r["readings"] : json::array();
  const json& doses = r.contains("doses") ? r["doses"] : json::array();
  for (std::size_t i = 0; i < series.size(); ++i) {
    const Series& s = series[i];
    std::vector<std::vector<svg::XY>> segments(1);
    std::vector<double> values;
    for (const auto& row : readings) {
      const auto x = x_of(row["time"]);
      const json& v = row.contains(s.key) ? row[s.key] : json();
      if (!x || !v.is_number()) {
        if (!segments.back().empty()) segments.emplace_back();
        continue;
      }
      segments.back().emplace_back(*x, v.get<double>());
      values.push_back(v.get<double>());
    }
    const double top = kTop + static_cast<double>(i) * (kPanelH + kGap);
    svg::Plot plot(doc, kLeft, top, kPlotW, kPanelH, xr, y_range(values, s));
    plot.axes(x_label, s.unit, 10, 5, true);
    // Doses first, so the curve is drawn over them.
    double legend_x = plot.right() - 8;
    for (auto it = s.pumps.rbegin(); it != s.pumps.rend(); ++it) {
      const auto style = std::find_if(std::begin(kPumpStyles), std::end(kPumpStyles),
                                      [&](const PumpStyle& p) { return std::string(p.pump) == *it; });
      std::size_t count = 0;
      for (const auto& d : doses) {
        if (d.value("pump", "") != *it) continue;
        const auto x = x_of(d["created_at"]);
        if (!x) continue;
        ++count;
        const double px = plot.px(*x);
        const bool failed = d.value("state", "") == "rejected";
        doc.line(px, plot.top(), px, plot.bottom(), style->color, 1.2, true);
        doc.circle(px, plot.top() + 7, 4, failed ? svg::kWhite : style->color, style->color);
        if (doses.size() <= 24) {
          doc.text(px + 5, plot.top() + 20, fixed(d["pulse_ms"], 0) + " ms",
                   {.size = 10, .color = style->color});
        }
      }
      const std::string entry = std::string(style->label) + " dose (" + std::to_string(count) + ")";
      doc.text(legend_x, plot.top() - 6, entry,
               {.size = 11, .anchor = svg::Anchor::end, .color = style->color, .bold = true});
      legend_x -= 9.0 * static_cast<double>(entry.size()) + 16;
    }
    for (const auto& seg : segments) {
      if (seg.size() == 1) plot.marker(seg[0].first, seg[0].second, s.color, 2);
      if (seg.size() > 1) plot.polyline(seg, s.color, 2);
    }
    doc.text(plot.left(), plot.top() - 6, s.title, {.size = 13, .color = s.color, .bold = true});
    if (values.empty()) {
      doc.text((plot.left() + plot.right()) / 2, (plot.top() + plot.bottom()) / 2,
               "no readings in this range", {.size = 13, .anchor = svg::Anchor::middle, .color = svg::kGrey});
    }
  }
  return doc.str();
}

std::vector<std::string> split_kinds(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  for (std::string k; std::getline(ss, k, ',');) {
    if (std::find(std::begin(kAllKinds), std::end(kAllKinds), k) == std::end(kAllKinds)) {
      throw UsageError("unknown kind '" + k +
                       "' (expected readings, doses, cycles, alarms, fills, events)");
    }
    if (std::find(out.begin(), out.end(), k) == out.end()) out.push_back(k);
  }
  if (out.empty()) throw UsageError("--kinds needs at least one kind");
  return out;
}

// hydrod answers a big range in pages (docs/socket.md, "next"); this
// follows them and returns the rows of every page as one result.
json fetch_history(Context& ctx, const json& request) {
  json result = call(ctx, request);
  json next = result.value("next", json());
  while (next.is_object()) {
    json page = call(ctx, next);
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

int cmd_history(ArgList& a, Context& ctx) {
  const std::int64_t now = ctx.now_ms();
  const auto time_opt = [&](const char* name, const std::string& fallback) {
    const std::string text = a.value(name).value_or(fallback);
    const auto t = parse_time_arg(text, now);
    if (!t) {
      throw UsageError(std::string(name) + " '" + text +
                       "' is not a time (try 2h, 3d, 2024-05-01T10:00 or @1714557600)");
    }
    return *t;
  };
  const std::int64_t since = time_opt("--since", "24h");
  const std::int64_t until = time_opt("--until", "now");
  if (since > until) throw UsageError("--since is after --until");
  const auto kinds_arg = a.value("--kinds");
  const auto limit_arg = a.value("--limit");
  const auto bucket_arg = a.value("--bucket");
  const bool csv = a.flag("--csv"), as_json = a.flag("--json");
  const auto svg_file = a.value("--svg");
  a.positionals(0, 0);
  if (int(csv) + int(as_json) + int(svg_file.has_value()) > 1) {
    throw UsageError("give at most one of --csv, --json, --svg");
  }

  std::vector<std::string> kinds;
  if (kinds_arg) {
    kinds = split_kinds(*kinds_arg);
  } else if (csv) {
    kinds = {"readings"};
  } else if (svg_file) {
    kinds = {"readings", "doses"};
  }
  if (csv && kinds.size() != 1) throw UsageError("--csv writes one kind; pick it with --kinds");

  json req = {{"cmd", "history"},
              {"since_s", static_cast<double>(since) / 1000.0},
              {"until_s", static_cast<double>(until) / 1000.0}};
  if (!kinds.empty()) req["kinds"] = kinds;
  if (limit_arg) {
    const double l = parse_number(*limit_arg, "--limit");
    if (l < 1 || l > 100'000 || l != std::floor(l)) throw UsageError("--limit must be an integer in 1..100000");
    req["limit"] = static_cast<std::int64_t>(l);
  }
  if (bucket_arg) {
    const double b = parse_number(*bucket_arg, "--bucket");
    if (b < 1 || b > 86'400 * 31) throw UsageError("--bucket must be 1..2678400 seconds");
    req["bucket_s"] = b;
  } else if (svg_file) {
    // About 1500 points across the plot: more would not be visible.
    const double b = std::floor(static_cast<double>(until - since) / 1000.0 / 1500.0);
    if (b >= 1) req["bucket_s"] = b;
  }

  const json r = fetch_history(ctx, req);
  if (as_json) {
    ctx.out << r.dump(2) << '\n';
  } else if (csv) {
    write_csv(kinds[0], r.value(kinds[0], json::array()), ctx.out);
  } else if (svg_file) {
    std::ofstream f(*svg_file, std::ios::binary | std::ios::trunc);
    f << history_svg(r, since, until);
    f.close();
    if (!f) throw std::runtime_error(*svg_file + ": cannot write the plot");
    ctx.out << "wrote " << *svg_file << " (" << r.value("readings", json::array()).size()
            << " readings, " << r.value("doses", json::array()).size() << " doses)\n";
  } else {
    write_text(r, ctx.out);
  }
  return kOk;
}

}  // namespace hydro::cli
