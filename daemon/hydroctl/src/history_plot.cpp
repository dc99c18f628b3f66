// The history plot: three panels over one time axis in local time.
#include "history_plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <iomanip>
#include <sstream>

#include "commands.hpp"
#include "hydro/common/svg.hpp"
#include "hydro/history/time.hpp"

namespace hydro::cli {

using nlohmann::json;

namespace {

// ---------------------------------------------------------------- time

std::tm local_tm(std::int64_t ms) {
  const auto t = static_cast<std::time_t>(std::floor(static_cast<double>(ms) / 1000.0));
  std::tm tm{};
  localtime_r(&t, &tm);
  return tm;
}

std::string local_text(std::int64_t ms, const char* fmt) {
  const std::tm tm = local_tm(ms);
  std::ostringstream o;
  o << std::put_time(&tm, fmt);
  return o.str();
}

// "CEST (UTC+02:00)": the zone's abbreviation and its offset then.
std::string zone_at(std::int64_t ms) {
  const std::tm tm = local_tm(ms);
  const long off_min = tm.tm_gmtoff / 60;
  const std::string name = tm.tm_zone ? tm.tm_zone : "local";
  if (off_min == 0 && (name == "UTC" || name == "GMT")) return "UTC";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%s (UTC%c%02ld:%02ld)", name.c_str(),
                off_min < 0 ? '-' : '+', std::labs(off_min) / 60, std::labs(off_min) % 60);
  return buf;
}

std::string zone_text(std::int64_t t0, std::int64_t t1) {
  const std::string a = zone_at(t0), b = zone_at(t1);
  return a == b ? a : a + " to " + b;
}

std::optional<std::int64_t> ms_of(const json& iso) {
  if (!iso.is_string()) return std::nullopt;
  return history::parse_iso8601_utc(iso.get<std::string>());
}

// The first and last reading or dose; the queried range when there is none.
std::pair<std::int64_t, std::int64_t> extent(const json& r, std::int64_t since_ms,
                                             std::int64_t until_ms) {
  std::optional<std::int64_t> lo, hi;
  const auto take = [&](const json& iso) {
    if (const auto t = ms_of(iso)) {
      lo = std::min(lo.value_or(*t), *t);
      hi = std::max(hi.value_or(*t), *t);
    }
  };
  for (const auto& row : r.value("readings", json::array())) take(row["time"]);
  for (const auto& d : r.value("doses", json::array())) take(d["created_at"]);
  if (!lo) return {since_ms, until_ms};
  // One sample still gets an axis a minute wide.
  if (*hi - *lo < 60'000) return {*lo - 30'000, *lo + 30'000};
  return {*lo, *hi};
}

// Ticks at round local times (x in seconds since t0), at most about 9.
std::vector<svg::Tick> time_ticks(std::int64_t t0, std::int64_t t1) {
  static constexpr std::int64_t kSteps[] = {10,    15,    30,    60,    120,    300,    600,
                                            900,   1800,  3600,  7200,  10800,  21600,  43200,
                                            86400, 172800, 432000, 604800, 1209600};
  constexpr std::int64_t kDay = 86400;
  const std::int64_t span_s = std::max<std::int64_t>((t1 - t0) / 1000, 1);
  std::int64_t step = kSteps[std::size(kSteps) - 1];
  for (auto s : kSteps) {
    if (span_s / s <= 8) {
      step = s;
      break;
    }
  }
  std::vector<std::int64_t> at_s;  // unix seconds
  if (step < kDay) {
    // Round in local time: 14:00 is a tick in Berlin as 12:00 is in UTC.
    // `l` counts local seconds; each tick takes the offset in force near it,
    // so ticks stay on round local hours across a clock change.
    const std::int64_t off0 = local_tm(t0).tm_gmtoff;
    const std::int64_t start = t0 / 1000 + off0;
    for (std::int64_t l = (start + step - 1) / step * step; (l - off0 - 7200) * 1000 <= t1; l += step) {
      const std::int64_t t = l - local_tm((l - off0) * 1000).tm_gmtoff;
      if (t * 1000 >= t0 && t * 1000 <= t1 && (at_s.empty() || t > at_s.back())) at_s.push_back(t);
    }
  } else {
    // Local midnights (a day is 23 or 25 hours across a clock change).
    std::tm tm = local_tm(t0);
    tm.tm_hour = tm.tm_min = tm.tm_sec = 0;
    tm.tm_isdst = -1;
    for (int i = 0; i < 400; ++i, ++tm.tm_mday, tm.tm_isdst = -1) {
      std::tm copy = tm;
      const std::int64_t t = std::mktime(&copy);
      if (t * 1000 > t1) break;
      if (t * 1000 >= t0 && (i % (step / kDay)) == 0) at_s.push_back(t);
    }
  }
  const char* fmt = step < 60 ? "%H:%M:%S" : step < kDay ? "%H:%M" : "%b %d";
  std::vector<svg::Tick> out;
  for (auto t : at_s) {
    const std::int64_t ms = t * 1000;
    const bool midnight = step < kDay && local_text(ms, "%H:%M:%S") == "00:00:00";
    out.push_back({static_cast<double>(ms - t0) / 1000.0, local_text(ms, midnight ? "%b %d" : fmt)});
  }
  return out;
}

// ---------------------------------------------------------------- panels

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

std::string number(double v, int decimals) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

// The band of a panel: lo, hi and how it reads in the header.
struct PanelBand {
  double lo, hi;
  std::string text;
};
std::optional<PanelBand> panel_band(const Series& s, const std::optional<PlotBand>& b) {
  if (!b) return std::nullopt;
  const std::string from = " (" + b->source + ")";
  if (std::string(s.key) == "ph")
    return PanelBand{b->ph_min, b->ph_max,
                     "band " + number(b->ph_min, 2) + "\u2013" + number(b->ph_max, 2) + from};
  if (std::string(s.key) == "tds_ppm")
    return PanelBand{b->tds_min_ppm, b->tds_max_ppm,
                     "band " + number(b->tds_min_ppm, 0) + "\u2013" + number(b->tds_max_ppm, 0) +
                         " ppm" + from};
  return std::nullopt;
}

svg::Range y_range(std::vector<double> v, const Series& s, const std::optional<PanelBand>& band) {
  if (v.empty()) return s.fallback;
  if (band) {  // the band is always in view, so a run far from it shows how far
    v.push_back(band->lo);
    v.push_back(band->hi);
  }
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

svg::Color tint(svg::Color c, double keep) {
  const auto ch = [keep](std::uint8_t x) {
    return static_cast<std::uint8_t>(std::lround(255 - (255 - x) * keep));
  };
  return {ch(c.r), ch(c.g), ch(c.b)};
}

struct DoseMark {
  double x = 0;  // pixels
  std::string label;
  svg::Color color;
  bool failed = false;
};

constexpr double kLabelSize = 10, kLabelRow = 12, kLabelGap = 4;
constexpr int kLabelRows = 3;

// Marker lines and dots, then labels staggered into rows; when they would
// not fit, none (the legend counts them and says where the list is).
bool draw_doses(svg::Document& doc, const svg::Plot& plot, std::vector<DoseMark> marks) {
  std::sort(marks.begin(), marks.end(), [](const DoseMark& a, const DoseMark& b) { return a.x < b.x; });
  std::vector<double> left, width;
  for (const auto& m : marks) {
    doc.line(m.x, plot.top(), m.x, plot.bottom(), m.color, 1.2, true);
    doc.circle(m.x, plot.top() + 7, 4, m.failed ? svg::kWhite : m.color, m.color);
    const double w = svg::text_width(m.label, kLabelSize);
    // Right of the marker, or left of it where it would leave the panel.
    left.push_back(m.x + 5 + w <= plot.right() ? m.x + 5 : m.x - 5 - w);
    width.push_back(w);
  }
  const auto rows = stagger_labels(left, width, kLabelRows, kLabelGap);
  if (!rows) return false;
  for (std::size_t i = 0; i < marks.size(); ++i) {
    doc.text(left[i], plot.top() + 20 + kLabelRow * (*rows)[i], marks[i].label,
             {.size = kLabelSize, .color = marks[i].color, .css_class = "dose-label"});
  }
  return true;
}

struct PanelData {
  std::vector<std::vector<svg::XY>> segments{1};  // split at gaps
  std::vector<double> values;
};

PanelData panel_data(const json& readings, const Series& s, std::int64_t t0) {
  PanelData d;
  for (const auto& row : readings) {
    const auto t = ms_of(row["time"]);
    const json& v = row.contains(s.key) ? row[s.key] : json();
    if (!t || !v.is_number()) {
      if (!d.segments.back().empty()) d.segments.emplace_back();
      continue;
    }
    d.segments.back().emplace_back(static_cast<double>(*t - t0) / 1000.0, v.get<double>());
    d.values.push_back(v.get<double>());
  }
  return d;
}

struct Frame {
  std::int64_t t0, t1;
  std::vector<svg::Tick> ticks;
  std::string x_label;
};

using Legend = std::vector<std::pair<std::string, svg::Color>>;

// The doses of this panel's pumps as marks, and a legend entry per pump.
std::vector<DoseMark> dose_marks(const json& doses, const Series& s, const svg::Plot& plot,
                                 std::int64_t t0, Legend& legend) {
  std::vector<DoseMark> marks;
  for (const char* pump : s.pumps) {
    const auto& style = *std::find_if(std::begin(kPumpStyles), std::end(kPumpStyles),
                                      [&](const PumpStyle& p) { return std::string(p.pump) == pump; });
    std::size_t count = 0;
    for (const auto& d : doses) {
      const auto t = ms_of(d["created_at"]);
      if (d.value("pump", "") != pump || !t) continue;
      ++count;
      const json& ms = d["pulse_ms"];
      marks.push_back({plot.px(static_cast<double>(*t - t0) / 1000.0),
                       (ms.is_number() ? number(ms.get<double>(), 0) : "?") + " ms", style.color,
                       d.value("state", "") == "rejected"});
    }
    legend.emplace_back(std::string(style.label) + " dose (" + std::to_string(count) + ")",
                        style.color);
  }
  return marks;
}

// Above the panel: its title and band at the left, the legend at the right,
// and between them, when the labels were left out, where the doses are.
void draw_header(svg::Document& doc, const svg::Plot& plot, const Series& s,
                 const std::optional<PanelBand>& band, const Legend& legend, bool labelled) {
  const double y = plot.top() - 6;
  doc.text(plot.left(), y, s.title, {.size = 13, .color = s.color, .bold = true});
  double left_end = plot.left() + svg::text_width(s.title, 13, true);
  if (band) {
    doc.text(left_end + 10, y, band->text, {.size = 11, .color = svg::kGrey, .css_class = "band-label"});
    left_end += 10 + svg::text_width(band->text, 11);
  }
  double legend_x = plot.right() - 8;
  for (auto it = legend.rbegin(); it != legend.rend(); ++it) {  // right to left
    doc.text(legend_x, y, it->first,
             {.size = 11, .anchor = svg::Anchor::end, .color = it->second, .bold = true});
    legend_x -= svg::text_width(it->first, 11, true) + 16;
  }
  constexpr const char* kNote = "doses too close to label (--kinds doses lists them)";
  if (!labelled && left_end + 16 + svg::text_width(kNote, 10) <= legend_x) {
    doc.text(left_end + 16, y, kNote, {.size = 10, .color = svg::kGrey, .css_class = "dose-note"});
  }
}

void draw_panel(svg::Document& doc, double top, const Series& s, const json& r,
                const std::optional<PlotBand>& plot_band, const Frame& f) {
  constexpr double kLeft = 80, kPlotW = 800, kPanelH = 190;
  const PanelData data = panel_data(r.value("readings", json::array()), s, f.t0);
  const auto band = panel_band(s, plot_band);
  const svg::Range xr{0, std::max(static_cast<double>(f.t1 - f.t0) / 1000.0, 1.0)};
  svg::Plot plot(doc, kLeft, top, kPlotW, kPanelH, xr, y_range(data.values, s, band));
  if (band && !data.values.empty()) {  // behind the grid, the doses and the curve
    const double y_hi = std::max(plot.py(band->hi), plot.top());
    const double y_lo = std::min(plot.py(band->lo), plot.bottom());
    doc.rect(plot.left(), y_hi, plot.right() - plot.left(), y_lo - y_hi, tint(s.color, 0.16),
             std::nullopt, 1, false, "band");
  }
  plot.axes(f.x_label, s.unit, f.ticks, 5, true);
  Legend legend;
  const bool labelled =
      draw_doses(doc, plot, dose_marks(r.value("doses", json::array()), s, plot, f.t0, legend));
  for (const auto& seg : data.segments) {
    if (seg.size() == 1) plot.marker(seg[0].first, seg[0].second, s.color, 2);
    if (seg.size() > 1) plot.polyline(seg, s.color, 2);
  }
  draw_header(doc, plot, s, band, legend, labelled);
  if (data.values.empty()) {
    doc.text((plot.left() + plot.right()) / 2, (plot.top() + plot.bottom()) / 2,
             "no readings in this range", {.size = 13, .anchor = svg::Anchor::middle, .color = svg::kGrey});
  }
}

}  // namespace

std::optional<std::vector<int>> stagger_labels(const std::vector<double>& left,
                                               const std::vector<double>& width, int rows,
                                               double gap) {
  // Greedy, in order of left edge: each label takes the top row whose last
  // label ends (plus the gap) before it starts.
  std::vector<std::size_t> order(left.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](auto a, auto b) { return left[a] < left[b]; });
  std::vector<double> row_end(static_cast<std::size_t>(rows), -1e300);
  std::vector<int> out(left.size(), 0);
  for (auto i : order) {
    const auto free = std::find_if(row_end.begin(), row_end.end(),
                                   [&](double end) { return end + gap <= left[i]; });
    if (free == row_end.end()) return std::nullopt;
    *free = left[i] + width[i];
    out[i] = static_cast<int>(free - row_end.begin());
  }
  return out;
}

std::string history_svg(const json& r, const std::optional<PlotBand>& band, std::int64_t since_ms,
                        std::int64_t until_ms) {
  const auto [t0, t1] = extent(r, since_ms, until_ms);
  const Frame frame{t0, t1, time_ticks(t0, t1), "local time, " + zone_text(t0, t1)};
  const std::vector<Series> series = {
      {"ph", "pH", "pH", {31, 119, 180}, {4, 8}, 0.5, {"ph_up", "ph_down"}},
      {"tds_ppm", "TDS", "TDS (ppm)", {44, 160, 44}, {0, 1500}, 50, {"ab_mix"}},
      {"volume_l", "Volume", "volume (L)", {23, 190, 207}, {0, 25}, 1, {"water"}},
  };
  constexpr double kWidth = 960, kPanelH = 190, kGap = 62, kTop = 64;
  svg::Document doc(kWidth, kTop + 3 * (kPanelH + kGap) + 10);
  doc.rect(0, 0, doc.width(), doc.height(), svg::kWhite);
  doc.text(kWidth / 2, 26,
           "hydrod history " + local_datetime(t0) + " .. " + local_datetime(t1) + " " +
               local_text(t1, "%Z"),
           {.size = 16, .anchor = svg::Anchor::middle, .bold = true});
  doc.text(kWidth / 2, 46,
           std::string(band ? "shaded: the band in force; " : "no band known (give --config FILE); ") +
               "doses marked by pump; gaps are missing or faulty readings",
           {.size = 11, .anchor = svg::Anchor::middle, .color = svg::kGrey});
  for (std::size_t i = 0; i < series.size(); ++i)
    draw_panel(doc, kTop + static_cast<double>(i) * (kPanelH + kGap), series[i], r, band, frame);
  return doc.str();
}

}  // namespace hydro::cli
