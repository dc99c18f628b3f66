// The daily digest's pure part on a virtual clock: local days, when it is
// due (once a day, at `at`), what it adds up, and its identity, which makes
// a digest built again after a restart the same alert.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "hydro/alerts/digest.hpp"
#include "hydro/alerts/rules.hpp"

namespace hydro::alerts {
namespace {

constexpr std::int64_t kT0 = 1'800'000'000'000;  // 2027-01-15 08:00:00 UTC

TEST(AlertDigest, LocalDaysAcrossZonesAndMonths) {
  struct Case {
    std::int64_t wall_ms;
    std::int64_t offset_s;
    const char* day;
  } const cases[] = {
      {kT0, 0, "2027-01-15"},
      {kT0, -9 * 3600, "2027-01-14"},       // 23:00 the day before
      {kT0, 16 * 3600, "2027-01-16"},       // 00:00 the next day
      {0, 0, "1970-01-01"},
      {-1, 0, "1969-12-31"},
      {1'709'251'200'000, 0, "2024-03-01"},  // after a leap day
  };
  for (const auto& c : cases) {
    const auto d = local_day(c.wall_ms, c.offset_s);
    EXPECT_EQ(d.str(), c.day) << c.wall_ms << " " << c.offset_s;
    EXPECT_EQ(local_day(day_start_ms(d, c.offset_s), c.offset_s), d);
    EXPECT_EQ(local_day(day_start_ms(d, c.offset_s) - 1, c.offset_s), previous(d));
  }
  EXPECT_EQ(previous({2024, 3, 1}).str(), "2024-02-29");
  EXPECT_EQ(previous({2027, 1, 1}).str(), "2026-12-31");
}

// Minute by minute over three days and a restart: due once a day at 08:00.
TEST(AlertDigest, DueOnceADayAtItsTimeAndAgainAfterARestart) {
  const std::int64_t offset_s = 3600;  // UTC+1
  const int at = 8 * 60;
  std::optional<Day> done;
  std::vector<std::string> sent;  // "<today> <local hh:mm>"
  const auto start = day_start_ms({2027, 1, 15}, offset_s);
  for (std::int64_t m = 0; m < 3 * 1440; ++m) {
    const auto wall = start + m * 60'000;
    const auto today = local_day(wall, offset_s);
    const int minute = static_cast<int>(m % 1440);
    if (m == 1440 + 9 * 60) done.reset();  // hydrod restarts at 09:00 on day 2
    if (digest_due(at, today, minute, done)) {
      done = today;
      sent.push_back(today.str() + " " + std::to_string(minute / 60) + ":" +
                     std::to_string(minute % 60));
    }
  }
  // Day 2's digest is built again after the restart: the same key, which the
  // outbox keeps once (AlertDelivery.OutageAndRestartGiveExactlyOnce).
  EXPECT_EQ(sent, (std::vector<std::string>{"2027-01-15 8:0", "2027-01-16 8:0", "2027-01-16 9:0",
                                            "2027-01-17 8:0"}));
  EXPECT_EQ(digest_key(previous({2027, 1, 16})), "digest.2027-01-15");
}

TEST(AlertDigest, AddsUpDosesChemicalAndTimeInBand) {
  DigestInput in;
  in.day = {2027, 1, 14};
  in.doses = {{"ph_down", 500, 1.0}, {"ab_mix", 2000, 4.0}, {"ph_down", 1500, 3.0},
              {"ph_up", 300, std::nullopt}};
  in.band = {5.8, 6.2, 800, 1200};
  in.readings = {{6.0, 1000}, {6.3, 1000}, {6.1, 1300}, {std::nullopt, 900}, {5.8, std::nullopt}};
  const auto s = summarize(in);
  ASSERT_EQ(s.pumps.size(), 3u);
  EXPECT_EQ(s.pumps[0].pump, "ph_down");
  EXPECT_EQ(s.pumps[0].doses, 2);
  EXPECT_EQ(s.pumps[0].pulse_ms, 2000);
  EXPECT_DOUBLE_EQ(*s.pumps[0].volume_ml, 4.0);
  EXPECT_FALSE(s.pumps[2].volume_ml);  // ph_up: a dose without a volume
  EXPECT_DOUBLE_EQ(*s.ph_in_band, 3.0 / 4.0);   // 6.3 is out; the unknown is not counted
  EXPECT_DOUBLE_EQ(*s.tds_in_band, 3.0 / 4.0);  // 1300 is out
  const auto text = digest_message(in, s);
  EXPECT_NE(text.find("ph_down: 2 doses, 2.0 s (4.0 mL)"), std::string::npos) << text;
  EXPECT_NE(text.find("ph_up: 1 dose, 0.3 s (mL not known)"), std::string::npos) << text;
  EXPECT_NE(text.find("pH 75%, TDS 75%"), std::string::npos) << text;
  EXPECT_NE(text.find("Bottles: none stated"), std::string::npos) << text;
  in.bottles = {{"ph_down", 812, 10.25}, {"ph_up", 40, std::nullopt}};
  const auto with_bottles = digest_message(in, s);
  EXPECT_NE(with_bottles.find("ph_down: 812 mL left, 10.2 days at the recent use"), std::string::npos)
      << with_bottles;
  EXPECT_TRUE(with_bottles.ends_with("\n  ph_up: 40 mL left")) << with_bottles;
  EXPECT_EQ(digest_title("rack1", in.day), "rack1: daily digest 2027-01-14");
}

TEST(AlertDigest, AQuietDayAndNoReadings) {
  DigestInput in;
  in.day = {2027, 1, 14};
  in.band = {5.8, 6.2, 800, 1200};
  const auto s = summarize(in);
  EXPECT_FALSE(s.ph_in_band);
  const auto text = digest_message(in, s);
  EXPECT_NE(text.find("Doses on 2027-01-14: none"), std::string::npos) << text;
  EXPECT_NE(text.find("pH no readings, TDS no readings"), std::string::npos) << text;
}

// Through the rules: info, to the channels that take info, under the day's key.
TEST(AlertDigest, RulesSendItAsInfoUnderTheDaysKey) {
  AlertsConfig cfg;
  ChannelConfig all, pager;
  all.name = "all";
  pager.name = "pager";
  pager.min_severity = Severity::warning;
  cfg.channels = {all, pager};
  Rules rules(cfg, "rack1");
  const auto out = rules.digest({2027, 1, 14}, "t", "m", {kT0, 8 * 60});
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].channel, 0u);
  EXPECT_EQ(out[0].key, "digest.2027-01-14");
  EXPECT_EQ(out[0].kind, Notification::Kind::digest);
  EXPECT_EQ(out[0].severity, Severity::info);
}

}  // namespace
}  // namespace hydro::alerts
