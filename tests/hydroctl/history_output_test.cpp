// `hydroctl history` against a test server that answers from a real SQLite
// history file through hydro::history, as hydrod does.
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <regex>

#include <gtest/gtest.h>

#include "hydro/history/history.hpp"
#include "test_server.hpp"

namespace hydro::cli::test {
namespace {

constexpr std::int64_t kStart = kNow - 3'600'000;  // one hour of history

// One hour of a rack starting acid and lean, like the paper's runs: two pH Up
// steps (Fig. 11), AB mix doses raising TDS (Fig. 13), one top-up fill, and a
// sonar outage leaving a gap in the volume curve.
void record_a_session(history::History& h) {
  double ph = 4.5, tds = 300, volume = 19.4;
  double ph_target = ph, tds_target = tds;
  std::int64_t id = 0;
  const auto dose = [&](std::int64_t t, const char* pump, int ms, const char* why) {
    history::DoseRecord d;
    d.id = ++id;
    d.pump = pump;
    d.pulse_ms = ms;
    d.volume_ml = ms / 500.0;
    d.reason = why;
    d.created_ms = t;
    h.dose_pending(d);
    h.dose_sent(d.id, t + 20);
    h.dose_done(d.id, t + 20 + ms);
  };
  for (std::int64_t t = kStart; t <= kNow; t += 10'000) {
    const std::int64_t m = (t - kStart) / 60'000;
    const bool minute = (t - kStart) % 60'000 == 0;
    if (minute && m == 2) { dose(t, "ph_up", 2500, "fis: ph=4.50"); ph_target = 5.2; }
    if (minute && m == 14) { dose(t, "ph_up", 1400, "fis: ph=5.20"); ph_target = 5.9; }
    if (minute && m == 26) { dose(t, "ab_mix", 6000, "fis: tds=300 ppm"); tds_target = 620; }
    if (minute && m == 38) { dose(t, "ab_mix", 4000, "fis: tds=620 ppm"); tds_target = 830; ph_target -= 0.1; }
    if (minute && m == 8) {
      const auto f = h.fill_started(t, volume, "19.4 L < 19.5 L");
      dose(t, "water", 30'000, "fill");
      h.fill_finished(f, t + 30'000, 20.0, "target_reached");
    }
    // First-order mixing towards the target, as in the paper's responses.
    ph += (ph_target - ph) * 0.04;
    tds += (tds_target - tds) * 0.05;
    if (m >= 8 && volume < 20.0) volume = std::min(20.0, volume + 0.2);
    volume -= 0.0002;  // evaporation and uptake
    history::Reading r;
    r.wall_ms = t;
    r.ph = ph + 0.01 * std::sin(static_cast<double>(t) / 7e4);
    r.tds_ppm = tds;
    r.temperature_c = 25.0;
    if (m < 44 || m > 48) r.volume_l = volume;  // sonar fault
    if (!r.volume_l) r.faults = {"sonar_no_echo"};
    r.ph_adc = static_cast<int>(1023 - ph * 60);
    h.add_reading(r);
  }
}

struct HistoryFixture : ::testing::Test {
  TempDir dir;
  history::History store{[] {
                           history::HistoryConfig c;
                           c.db_file = "history.sqlite";
                           return c;
                         }(),
                         dir.file("")};
  TestServer server{dir.file("hydrod.sock"), [this](const json& req) -> std::optional<std::string> {
                      try {
                        return ok_reply(req, store.query(history::parse_history_query(req, kNow)));
                      } catch (const std::invalid_argument& e) {
                        return error_reply(req, "bad_request", e.what());
                      }
                    }};
  void SetUp() override { record_a_session(store); }
  CliResult cli(const std::vector<std::string>& args) { return run_cli(args, server.path()); }
};

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::size_t start = 0;
  for (std::size_t nl; (nl = text.find("\r\n", start)) != std::string::npos; start = nl + 2) {
    out.push_back(text.substr(start, nl - start));
  }
  return out;
}

TEST_F(HistoryFixture, CsvOfReadingsAndDoses) {
  auto r = cli({"history", "--since", "1h", "--csv"});
  ASSERT_EQ(r.code, kOk) << r.err;
  auto rows = lines(r.out);
  ASSERT_EQ(rows.size(), 1u + 361u);
  EXPECT_EQ(rows[0],
            "time,ph,tds_ppm,temperature_c,volume_l,ph_adc,tds_adc,temp_adc,echo_us,samples,faults");
  EXPECT_EQ(rows[1].rfind("2024-05-01T11:00:00.000Z,4.5", 0), 0u) << rows[1];
  EXPECT_NE(r.out.find(",,,,sonar_no_echo"), std::string::npos) << "fault row keeps blank cells";

  r = cli({"history", "--since", "1h", "--csv", "--kinds", "doses"});
  ASSERT_EQ(r.code, kOk) << r.err;
  rows = lines(r.out);
  ASSERT_EQ(rows.size(), 6u);
  EXPECT_EQ(rows[0], "id,created_at,pump,pulse_ms,volume_ml,state,sent_at,finished_at,reason,error");
  EXPECT_EQ(rows[1],
            "1,2024-05-01T11:02:00.000Z,ph_up,2500,5.0,done,2024-05-01T11:02:00.020Z,"
            "2024-05-01T11:02:02.520Z,fis: ph=4.50,");

  r = cli({"history", "--since", "1h", "--csv", "--kinds", "readings", "--bucket", "600"});
  ASSERT_EQ(r.code, kOk) << r.err;
  EXPECT_EQ(lines(r.out).size(), 1u + 7u) << r.out;  // 11:00..12:00 in 10-min buckets

  r = cli({"history", "--since", "2024-05-01T11:50:00Z", "--until", "2024-05-01T11:51:00Z", "--csv"});
  ASSERT_EQ(r.code, kOk) << r.err;
  EXPECT_EQ(lines(r.out).size(), 1u + 7u);
}

TEST_F(HistoryFixture, TextListsReadingsAndDoses) {
  const auto r = cli({"history", "--since", "10m", "--kinds", "readings,doses,fills"});
  ASSERT_EQ(r.code, kOk) << r.err;
  EXPECT_NE(r.out.find("readings (61)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("doses (0)"), std::string::npos) << r.out;
  const auto all = cli({"history", "--since", "1h", "--kinds", "doses,fills"});
  EXPECT_NE(all.out.find("2024-05-01 11:02:00  #1 ph_up      2500 ms    5.00 ml  done        fis: ph=4.50"),
            std::string::npos)
      << all.out;
  EXPECT_NE(all.out.find("19.4 L -> 20.0 L  target_reached"), std::string::npos) << all.out;
  const auto truncated = cli({"history", "--since", "1h", "--kinds", "readings", "--limit", "3"});
  EXPECT_NE(truncated.out.find("only the newest are shown"), std::string::npos) << truncated.out;
}

TEST_F(HistoryFixture, BadRangeFromTheDaemonIsExitOne) {
  const auto r = cli({"history", "--since", "@-5"});
  EXPECT_EQ(r.code, kFailed);
  EXPECT_NE(r.err.find("since_s is out of range"), std::string::npos) << r.err;
}

TEST_F(HistoryFixture, SvgPlotsPhTdsAndVolumeWithDosesMarked) {
  const std::string svg_file = std::string(HYDRO_TEST_OUTPUT_DIR) + "/history.svg";
  const auto r = cli({"history", "--since", "1h", "--svg", svg_file});
  ASSERT_EQ(r.code, kOk) << r.err;
  EXPECT_NE(r.out.find("361 readings, 5 doses"), std::string::npos) << r.out;
  std::ifstream in(svg_file);
  const std::string svg((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_NE(svg.find("<svg xmlns"), std::string::npos) << svg.substr(0, 200);
  for (const char* text : {">pH<", ">TDS<", ">Volume<", "pH Up dose (2)", "pH Down dose (0)",
                           "AB mix dose (2)", "water dose (1)", "minutes since 2024-05-01 11:00:00",
                           ">2500 ms<", ">6000 ms<"}) {
    EXPECT_NE(svg.find(text), std::string::npos) << "missing " << text;
  }
  // The sonar outage splits the volume curve: pH and TDS one line each, volume two.
  const std::regex polyline("<polyline");
  EXPECT_GE(std::distance(std::sregex_iterator(svg.begin(), svg.end(), polyline),
                          std::sregex_iterator()),
            4);
  if (std::string(HYDRO_RSVG_CONVERT).empty()) GTEST_SKIP() << "rsvg-convert not installed";
  const std::string png = std::string(HYDRO_TEST_OUTPUT_DIR) + "/history.png";
  const std::string cmd = std::string(HYDRO_RSVG_CONVERT) + " -o '" + png + "' '" + svg_file + "'";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << "the SVG does not render: " << cmd;
  EXPECT_GT(std::filesystem::file_size(png), 10'000u);
}

}  // namespace
}  // namespace hydro::cli::test
