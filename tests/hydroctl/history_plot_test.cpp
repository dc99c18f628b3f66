// `hydroctl history --svg` read at a glance: the band shaded, dose labels
// that never overlap, the x axis over the readings, local times with the
// zone named. Rendered to PNG with rsvg-convert where it is installed.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <regex>

#include "history_fixture.hpp"
#include "history_plot.hpp"
#include "hydro/common/svg.hpp"

namespace hydro::cli::test {
namespace {

struct Label {
  svg::Box box;
  std::string text;
};

// Every dose label in the SVG, with the box it takes.
std::vector<Label> dose_labels(const std::string& svg_text) {
  static const std::regex re(
      R"re(<text class="dose-label" x="([-0-9.]+)" y="([-0-9.]+)" font-size="([0-9.]+)" text-anchor="start"[^>]*>([^<]*)</text>)re");
  std::vector<Label> out;
  for (auto it = std::sregex_iterator(svg_text.begin(), svg_text.end(), re);
       it != std::sregex_iterator(); ++it) {
    const auto& m = *it;
    const svg::TextStyle style{.size = std::stod(m[3])};
    out.push_back({svg::text_box(std::stod(m[1]), std::stod(m[2]), m[4].str(), style), m[4]});
  }
  return out;
}

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

void expect_renders(const std::string& svg_file) {
  if (std::string(HYDRO_RSVG_CONVERT).empty()) return;
  const std::string png = svg_file.substr(0, svg_file.size() - 4) + ".png";
  const std::string cmd = std::string(HYDRO_RSVG_CONVERT) + " -o '" + png + "' '" + svg_file + "'";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << "the SVG does not render: " << cmd;
  EXPECT_GT(std::filesystem::file_size(png), 10'000u);
}

std::string out_file(const std::string& name) { return std::string(HYDRO_TEST_OUTPUT_DIR) + "/" + name; }

// Doses `every_ms` apart from `start`, alternating pH Up and pH Down, with
// pulse lengths like the issue's "1477 ms653 ms880 ms".
void add_doses(history::History& h, std::int64_t start, std::int64_t every_ms, int n) {
  static constexpr int kMs[] = {1477, 653, 880, 12000};
  for (int i = 0; i < n; ++i) {
    history::DoseRecord d;
    d.id = 100 + i;
    d.pump = i % 2 ? "ph_down" : "ph_up";
    d.pulse_ms = kMs[i % 4];
    d.volume_ml = d.pulse_ms / 500.0;
    d.reason = "test";
    d.created_ms = start + i * every_ms;
    h.dose_pending(d);
    h.dose_done(d.id, d.created_ms + d.pulse_ms);
  }
}

TEST(StaggerLabelsTest, RowsKeepLabelsApartOrGiveUp) {
  struct Case {
    std::vector<double> left;
    std::optional<std::vector<int>> rows;
  };
  const std::vector<Case> cases = {
      {{0, 100, 200}, std::vector<int>{0, 0, 0}},        // far apart: one row
      {{0, 20, 40, 60}, std::vector<int>{0, 1, 2, 0}},   // 50 wide, 20 apart: three rows
      {{60, 0, 40, 20}, std::vector<int>{0, 0, 2, 1}},   // order of the input does not matter
      {{0, 10, 20, 30}, std::nullopt},                    // would need a fourth row
      {{}, std::vector<int>{}},
  };
  for (const auto& c : cases) {
    const std::vector<double> width(c.left.size(), 50);
    EXPECT_EQ(stagger_labels(c.left, width, 3, 4), c.rows) << "case of " << c.left.size();
  }
}

TEST_F(HistoryFixture, TheBandIsShadedBehindPhAndTds) {
  const std::string file = out_file("band.svg");
  ASSERT_EQ(cli({"history", "--since", "1h", "--svg", file}).code, kOk);
  std::string svg = read_file(file);
  EXPECT_EQ(count(svg, "<rect class=\"band\""), 2u) << "pH and TDS, not volume";
  EXPECT_NE(svg.find(">band 5.50\u20136.50 (config)<"), std::string::npos);
  EXPECT_NE(svg.find(">band 1050\u20131400 ppm (config)<"), std::string::npos);
  EXPECT_LT(svg.find("<rect class=\"band\""), svg.find("<polyline")) << "the band is behind the curve";
  // The pH band spans 5.5..6.5 on the pH axis: its height is the axis's
  // pixels per pH unit, which the 5.0 and 6.0 grid ticks give.
  std::smatch m;
  ASSERT_TRUE(std::regex_search(svg, m, std::regex(R"re(<rect class="band" x="80" y="([0-9.]+)" width="800" height="([0-9.]+)")re")));
  const double band_top = std::stod(m[1]), band_h = std::stod(m[2]);
  EXPECT_GT(band_h, 20);
  EXPECT_GT(band_top, 64);

  hydrod->status_band = {{"ph_min", 5.8}, {"ph_max", 6.2}, {"tds_min_ppm", 900},
                         {"tds_max_ppm", 1200}, {"source", "operator"}};
  ASSERT_EQ(cli({"history", "--since", "1h", "--svg", file}).code, kOk);
  svg = read_file(file);
  EXPECT_NE(svg.find(">band 5.80\u20136.20 (operator)<"), std::string::npos);
  expect_renders(file);
}

TEST_F(HistoryFixture, DoseLabelsNeverOverlap) {
  struct Case {
    const char* name;
    std::int64_t every_ms;
    bool labelled;  // false: too crowded, the legend and a note instead
  };
  for (const Case c : {Case{"staggered", 100'000, true}, Case{"crowded", 20'000, false}}) {
    SCOPED_TRACE(c.name);
    TempDir d;
    FakeHydrod other(d);
    record_a_session(other.store);
    add_doses(other.store, kNow - 40 * 60'000, c.every_ms, 12);
    other.store.flush();
    const std::string file = out_file(std::string("labels-") + c.name + ".svg");
    const auto r = run_cli({"history", "--since", "1h", "--svg", file}, d.file("hydrod.sock"));
    ASSERT_EQ(r.code, kOk) << r.err;
    const std::string svg = read_file(file);
    const auto labels = dose_labels(svg);
    for (std::size_t i = 0; i < labels.size(); ++i)
      for (std::size_t j = i + 1; j < labels.size(); ++j)
        EXPECT_FALSE(labels[i].box.intersects(labels[j].box))
            << labels[i].text << " at " << labels[i].box.left << "," << labels[i].box.top
            << " overlaps " << labels[j].text << " at " << labels[j].box.left << ","
            << labels[j].box.top;
    if (c.labelled) {
      EXPECT_EQ(labels.size(), 12u + 5u) << "every dose labelled";
      std::set<double> rows;
      for (const auto& l : labels) rows.insert(l.box.top);
      EXPECT_GE(rows.size(), 2u) << "close labels go to a second row";
    } else {
      EXPECT_NE(svg.find("doses too close to label"), std::string::npos);
      EXPECT_NE(svg.find("pH Up dose (8)"), std::string::npos) << "the legend still counts them";
    }
    expect_renders(file);
  }
}

TEST_F(HistoryFixture, TheXAxisRunsFromTheFirstToTheLastReading) {
  // Three hours asked for, one recorded: the axis shows the hour, from the
  // first 7 s bucket (starting 10:59:58, holding 11:00:00) to the last.
  const std::string file = out_file("axis.svg");
  ASSERT_EQ(cli({"history", "--since", "3h", "--svg", file}).code, kOk);
  const std::string svg = read_file(file);
  EXPECT_NE(svg.find("hydrod history 2024-05-01 10:59:58 .. 2024-05-01 11:59:56 UTC"), std::string::npos);
  for (const char* tick : {">11:00<", ">11:30<", ">11:50<"})
    EXPECT_NE(svg.find(tick), std::string::npos) << tick;
  for (const char* tick : {">09:00<", ">10:00<", ">10:30<"})
    EXPECT_EQ(svg.find(tick), std::string::npos) << tick;
}

TEST_F(HistoryFixture, TimesAreLocalWithTheZoneNamed) {
  struct Case {
    const char* tz;  // POSIX TZ strings: no tzdata needed
    std::vector<const char*> texts;
  };
  const std::vector<Case> cases = {
      {"CET-1CEST,M3.5.0,M10.5.0/3",
       {"local time, CEST (UTC+02:00)", ">13:00<", ">14:00<", "13:00:00 .. 2024-05-01 14:00:00 CEST"}},
      {"EST5EDT,M3.2.0,M11.1.0", {"local time, EDT (UTC-04:00)", ">07:00<", ">08:00<"}},
      {"IST-5:30", {"local time, IST (UTC+05:30)", ">16:30<", ">17:30<"}},
      {"UTC0", {"local time, UTC<", ">11:00<"}},
  };
  for (const auto& c : cases) {
    const std::string file = out_file("tz.svg");
    ASSERT_EQ(cli({"history", "--since", "1h", "--svg", file}, c.tz).code, kOk);
    const std::string svg = read_file(file);
    for (const char* text : c.texts) EXPECT_NE(svg.find(text), std::string::npos) << c.tz << ": " << text;
  }
}

// Days of a rack left alone: pH creeps up, TDS falls, water is used; the
// controller doses pH Down, AB mix and water when they leave the band.
void record_days(history::History& h, std::int64_t start, std::int64_t span_ms, std::int64_t step_ms) {
  double ph = 6.0, tds = 1250, volume = 20;
  std::int64_t id = 1000;
  const auto dose = [&](std::int64_t t, const char* pump, int ms) {
    history::DoseRecord d;
    d.id = ++id;
    d.pump = pump;
    d.pulse_ms = ms;
    d.volume_ml = ms / 500.0;
    d.reason = "fis";
    d.created_ms = t;
    h.dose_pending(d);
    h.dose_done(d.id, t + ms);
  };
  const double per_day = static_cast<double>(step_ms) / 86'400'000.0;
  for (std::int64_t t = start; t <= start + span_ms; t += step_ms) {
    ph += 0.35 * per_day * 2;
    tds -= 120 * per_day * 2;
    volume -= 1.5 * per_day;
    if (ph > 6.45) { dose(t, "ph_down", 880); ph -= 0.4; }
    if (tds < 1060) { dose(t, "ab_mix", 4000); tds += 180; }
    if (volume < 18.6) { dose(t, "water", 30'000); volume = 20; }
    history::Reading r;
    r.wall_ms = t;
    r.ph = ph + 0.02 * std::sin(static_cast<double>(t) / 3.6e6);
    r.tds_ppm = tds;
    r.volume_l = volume;
    h.add_reading(r);
  }
  h.flush();
}

// The issue's run: five minutes after an alkaline start, three pH Down doses
// a mixing time apart, ending at pH 5.31 below the band.
void record_alkaline_start(history::History& h, std::int64_t start, std::int64_t, std::int64_t) {
  double ph = 7.6, target = 7.6;
  std::int64_t id = 2000;
  struct Step {
    std::int64_t at_ms;
    int pulse_ms;
    double to;
  };
  static constexpr Step kDoses[] = {{10'000, 1477, 6.6}, {80'000, 653, 5.9}, {150'000, 880, 5.31}};
  for (std::int64_t t = start; t <= start + 300'000; t += 2'000) {
    for (const auto& d : kDoses) {
      if (t - start != d.at_ms) continue;
      history::DoseRecord r;
      r.id = ++id;
      r.pump = "ph_down";
      r.pulse_ms = d.pulse_ms;
      r.volume_ml = d.pulse_ms / 500.0;
      r.reason = "fis";
      r.created_ms = t;
      h.dose_pending(r);
      h.dose_done(r.id, t + d.pulse_ms);
      target = d.to;
    }
    ph += (target - ph) * 0.08;
    history::Reading r;
    r.wall_ms = t;
    r.ph = ph;
    r.tds_ppm = 1180;
    r.volume_l = 19.8;
    h.add_reading(r);
  }
  h.flush();
}

TEST(HistoryPlotSpans, FiveMinutesOneDayThirtyDaysRender) {
  struct Case {
    const char* name;
    const char* since;
    std::int64_t span_ms, step_ms;
    std::vector<const char*> ticks;
    void (*record)(history::History&, std::int64_t, std::int64_t, std::int64_t) = record_days;
  };
  const std::vector<Case> cases = {
      {"5min", "5m", 300'000, 2'000, {">11:56<", ">11:58<", ">12:00<", ">1477 ms<", ">653 ms<", ">880 ms<"},
       record_alkaline_start},
      {"1day", "1d", 86'400'000, 10'000, {">15:00<", ">May 01<", ">09:00<"}},
      {"30days", "30d", 30 * 86'400'000LL, 60'000, {">Apr 06<", ">Apr 16<", ">May 01<"}},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    TempDir d;
    FakeHydrod rack(d);
    c.record(rack.store, kNow - c.span_ms, c.span_ms, c.step_ms);
    const std::string file = out_file(std::string("span-") + c.name + ".svg");
    const auto r = run_cli({"history", "--since", c.since, "--svg", file}, d.file("hydrod.sock"));
    ASSERT_EQ(r.code, kOk) << r.err;
    const std::string svg = read_file(file);
    EXPECT_EQ(count(svg, "<rect class=\"band\""), 2u);
    for (const char* tick : c.ticks) EXPECT_NE(svg.find(tick), std::string::npos) << tick;
    const auto labels = dose_labels(svg);
    for (std::size_t i = 0; i < labels.size(); ++i)
      for (std::size_t j = i + 1; j < labels.size(); ++j)
        EXPECT_FALSE(labels[i].box.intersects(labels[j].box)) << labels[i].text;
    expect_renders(file);
  }
}

TEST(HistoryPlotSpans, TicksStayOnLocalHoursAcrossAClockChange) {
  // Berlin goes from CET to CEST at 2024-03-31 01:00 UTC (02:00 -> 03:00).
  constexpr std::int64_t kEnd = 1'711'886'400'000;  // 2024-03-31T12:00:00Z, 14:00 CEST
  TempDir d;
  FakeHydrod rack(d);
  record_days(rack.store, kEnd - 86'400'000, 86'400'000, 60'000);
  const std::string file = out_file("dst.svg");
  const auto r = run_cli({"history", "--since", "2024-03-30T12:00:00Z", "--until", "2024-03-31T12:00:00Z",
                          "--svg", file},
                         d.file("hydrod.sock"), "CET-1CEST,M3.5.0,M10.5.0/3");
  ASSERT_EQ(r.code, kOk) << r.err;
  const std::string svg = read_file(file);
  EXPECT_NE(svg.find("local time, CET (UTC+01:00) to CEST (UTC+02:00)"), std::string::npos);
  for (const char* tick : {">15:00<", ">21:00<", ">Mar 31<", ">06:00<", ">09:00<", ">12:00<"})
    EXPECT_NE(svg.find(tick), std::string::npos) << tick;
  for (const char* tick : {">07:00<", ">10:00<", ">13:00<"})
    EXPECT_EQ(svg.find(tick), std::string::npos) << tick << ": an hour off after the change";
  expect_renders(file);
}

}  // namespace
}  // namespace hydro::cli::test
