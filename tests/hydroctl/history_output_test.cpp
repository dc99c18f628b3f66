// `hydroctl history` against a test server that answers from a real SQLite
// history file through hydro::history, as hydrod does.
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <regex>

#include <gtest/gtest.h>

#include "history_fixture.hpp"

namespace hydro::cli::test {
namespace {

TEST_F(HistoryFixture, CsvOfReadingsAndDoses) {
  auto r = cli({"history", "--since", "1h", "--csv"});
  ASSERT_EQ(r.code, kOk) << r.err;
  auto rows = lines(r.out);
  ASSERT_EQ(rows.size(), 1u + 361u);
  EXPECT_EQ(rows[0],
            "time,ph,tds_ppm,ec_ms_cm,temperature_c,volume_l,ph_adc,tds_adc,temp_adc,echo_us,samples,faults");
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

// hydroctl keeps to hydrod's range (limits::kMaxHistoryTimeS; issue 20: the
// two bounds differed), so a time hydrod would refuse is a usage error here.
TEST_F(HistoryFixture, BadRangeIsAUsageErrorBeforeAnyRequest) {
  const auto r = cli({"history", "--since", "@-5"});
  EXPECT_EQ(r.code, kUsage);
  EXPECT_NE(r.err.find("--since '@-5' is outside the history's range"), std::string::npos) << r.err;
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
                           "AB mix dose (2)", "water dose (1)", "local time, UTC<", ">11:00<", ">12:00<",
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
