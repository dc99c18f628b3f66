// The alert rules on a virtual clock: severity, min_severity, clears,
// de-duplication, repeats until acknowledged, restart identity, the
// throttle and quiet hours.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "hydro/alerts/rules.hpp"

namespace hydro::alerts {
namespace {

constexpr std::int64_t kMin = 60'000;
constexpr std::int64_t kHour = 60 * kMin;
constexpr std::int64_t kT0 = 1'800'000'000'000;  // 2027-01-15, a whole hour

ChannelConfig channel(std::string name, Severity min = Severity::info) {
  ChannelConfig c;
  c.name = std::move(name);
  c.min_severity = min;
  return c;
}

AlertsConfig two_channels() {
  AlertsConfig cfg;
  cfg.channels = {channel("all"), channel("pager", Severity::critical)};
  return cfg;
}

// Noon local unless told.
Time at(std::int64_t ms, int local_minute = 12 * 60) { return {kT0 + ms, local_minute}; }

AlarmEvent raised(std::int64_t id, std::string code) {
  return {AlarmEvent::Kind::raised, id, std::move(code), "because"};
}
AlarmEvent cleared(std::int64_t id, std::string code) {
  return {AlarmEvent::Kind::cleared, id, std::move(code), ""};
}
AlarmEvent acked(std::int64_t id, std::string code) {
  return {AlarmEvent::Kind::acked, id, std::move(code), ""};
}

std::vector<std::string> keys(const std::vector<Notification>& ns) {
  std::vector<std::string> out;
  for (const auto& n : ns) out.push_back(std::to_string(n.channel) + ":" + n.key);
  return out;
}

TEST(AlertSeverity, TableAndFallback) {
  struct Case {
    const char* code;
    Severity want;
  } cases[] = {
      {"sensor_ph", Severity::critical},         {"sensor_temperature", Severity::warning},
      {"no_effect_ph_down", Severity::critical}, {"no_effect_ab_mix", Severity::critical},
      {"calibration_due", Severity::info},       {"fill_timeout", Severity::critical},
      {"firmware_failsafe", Severity::critical}, {"probe_worn", Severity::warning},
      {"something_new", Severity::warning},      {"no_effect", Severity::warning},
  };
  for (const auto& c : cases) EXPECT_EQ(severity_of(c.code), c.want) << c.code;
  EXPECT_EQ(parse_severity("critical"), Severity::critical);
  EXPECT_EQ(parse_severity("Critical"), std::nullopt);
}

TEST(AlertRules, MinSeverityPerChannel) {
  struct Case {
    const char* code;
    std::vector<std::string> want;
  } cases[] = {
      {"sensor_ph", {"0:a1.raised", "1:a1.raised"}},
      {"probe_worn", {"0:a1.raised"}},
      {"calibration_due", {"0:a1.raised"}},
  };
  for (const auto& c : cases) {
    Rules r(two_channels(), "rack1");
    EXPECT_EQ(keys(r.on_event(raised(1, c.code), at(0))), c.want) << c.code;
  }
}

TEST(AlertRules, TextNamesReservoirCodeAndSeverity) {
  Rules r(two_channels(), "rack1");
  const auto out = r.on_event(raised(7, "sensor_ph"), at(0));
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].title, "rack1: sensor_ph (critical)");
  EXPECT_EQ(out[0].message, "because");
  EXPECT_EQ(out[0].severity, Severity::critical);
  EXPECT_EQ(out[0].alarm_id, 7);
  EXPECT_EQ(out[0].created_ms, kT0);
}

TEST(AlertRules, ClearsAreSentUnlessSwitchedOff) {
  for (const bool clears : {true, false}) {
    auto cfg = two_channels();
    cfg.send_clears = clears;
    Rules r(cfg, "rack1");
    r.on_event(raised(3, "link_down"), at(0));
    const auto out = r.on_event(cleared(3, "link_down"), at(kMin));
    const std::vector<std::string> want =
        clears ? std::vector<std::string>{"0:a3.cleared", "1:a3.cleared"}
               : std::vector<std::string>{};
    EXPECT_EQ(keys(out), want) << clears;
  }
}

TEST(AlertRules, SameAlarmRaisedTwiceIsOneAlert) {
  Rules r(two_channels(), "rack1");
  EXPECT_EQ(r.on_event(raised(4, "link_down"), at(0)).size(), 2u);
  EXPECT_TRUE(r.on_event(raised(4, "link_down"), at(kMin)).empty());
  // A new alarm of the same code (a new id) is a new alert.
  r.on_event(cleared(4, "link_down"), at(2 * kMin));
  EXPECT_EQ(keys(r.on_event(raised(5, "link_down"), at(3 * kMin))),
            (std::vector<std::string>{"0:a5.raised", "1:a5.raised"}));
}

TEST(AlertRules, RepeatsUntilAcknowledged) {
  auto cfg = two_channels();
  cfg.repeat_h = 12;
  Rules r(cfg, "rack1");
  r.on_event(raised(9, "sensor_ph"), at(0));
  EXPECT_TRUE(r.tick(at(12 * kHour - 1)).empty());
  EXPECT_EQ(keys(r.tick(at(12 * kHour))),
            (std::vector<std::string>{"0:a9.repeat1", "1:a9.repeat1"}));
  EXPECT_TRUE(r.tick(at(12 * kHour + kMin)).empty());
  // Missed ticks give one repeat, not a burst.
  EXPECT_EQ(keys(r.tick(at(37 * kHour))),
            (std::vector<std::string>{"0:a9.repeat3", "1:a9.repeat3"}));
  r.on_event(acked(9, "sensor_ph"), at(38 * kHour));
  EXPECT_TRUE(r.tick(at(48 * kHour)).empty());
}

TEST(AlertRules, RepeatOffWithZero) {
  auto cfg = two_channels();
  cfg.repeat_h = 0;
  Rules r(cfg, "rack1");
  r.on_event(raised(9, "sensor_ph"), at(0));
  EXPECT_TRUE(r.tick(at(100 * kHour)).empty());
}

TEST(AlertRules, RestartKeepsTheAlarmsIdentity) {
  // Before the restart.
  Rules before(two_channels(), "rack1");
  const auto first = keys(before.on_event(raised(11, "fill_timeout"), at(0)));
  // After: the same open alarm restored yields the same keys (the outbox
  // holds them already, so nothing goes out twice), and the repeat schedule
  // still counts from the raise.
  Rules after(two_channels(), "rack1");
  const auto again =
      keys(after.restore({{11, "fill_timeout", "because", kT0, false}}, at(5 * kHour)));
  EXPECT_EQ(again, first);
  EXPECT_TRUE(after.on_event(raised(11, "fill_timeout"), at(5 * kHour)).empty());
  EXPECT_TRUE(after.tick(at(11 * kHour)).empty());
  EXPECT_EQ(keys(after.tick(at(12 * kHour))),
            (std::vector<std::string>{"0:a11.repeat1", "1:a11.repeat1"}));
  // An acknowledged alarm restored does not repeat.
  Rules acked_after(two_channels(), "rack1");
  acked_after.restore({{12, "fill_timeout", "because", kT0, true}}, at(0));
  EXPECT_TRUE(acked_after.tick(at(30 * kHour)).empty());
}

TEST(AlertRules, ClearOfAnAlarmRaisedBeforeTheRestart) {
  Rules r(two_channels(), "rack1");
  EXPECT_EQ(keys(r.on_event(cleared(2, "sensor_ph"), at(0))),
            (std::vector<std::string>{"0:a2.cleared", "1:a2.cleared"}));
}

TEST(AlertRules, FloodGivesThrottleCountThenOneSummary) {
  struct Case {
    int throttle;
    int flaps;
  } cases[] = {{10, 1000}, {3, 500}, {1, 2}, {10, 4}};
  for (const auto& c : cases) {
    AlertsConfig cfg;
    cfg.channels = {channel("all")};
    cfg.throttle_per_hour = c.throttle;
    Rules r(cfg, "rack1");
    std::vector<Notification> sent;
    auto take = [&](std::vector<Notification> ns) {
      sent.insert(sent.end(), ns.begin(), ns.end());
    };
    for (int i = 0; i < c.flaps; ++i) {
      const std::int64_t t = i * 1000;  // a raise and a clear every second
      take(r.on_event(raised(i + 1, "sensor_tds"), at(t)));
      take(r.on_event(cleared(i + 1, "sensor_tds"), at(t + 500)));
      take(r.tick(at(t + 600)));
    }
    take(r.tick(at(kHour)));
    const int total = 2 * c.flaps;
    const bool over = total > c.throttle;
    ASSERT_EQ(static_cast<int>(sent.size()), (over ? c.throttle + 1 : total))
        << c.throttle << " " << c.flaps;
    if (over) {
      const auto& summary = sent.back();
      EXPECT_EQ(summary.kind, Notification::Kind::summary);
      EXPECT_EQ(summary.key, "summary." + std::to_string(kT0));
      EXPECT_EQ(summary.severity, Severity::critical);
      EXPECT_NE(summary.title.find(std::to_string(total - c.throttle) + " more alerts"),
                std::string::npos)
          << summary.title;
    }
    // The next hour opens a fresh window.
    EXPECT_EQ(r.on_event(raised(100000, "sensor_tds"), at(kHour + 1)).size(), 1u);
  }
}

// throttle_window_s: the summary comes when the window ends, not an hour
// later, and names the window; the next alert opens a fresh one.
TEST(AlertRules, AShortThrottleWindowEndsWithItsSummary) {
  AlertsConfig cfg;
  cfg.channels = {channel("all")};
  cfg.throttle_per_hour = 2;
  cfg.throttle_window_s = 10;
  Rules r(cfg, "rack1");
  std::size_t sent = 0;
  for (int i = 0; i < 5; ++i) sent += r.on_event(raised(i + 1, "sensor_tds"), at(i * 1000)).size();
  EXPECT_EQ(sent, 2u);
  EXPECT_TRUE(r.tick(at(9'999)).empty());
  const auto end = r.tick(at(10'000));
  ASSERT_EQ(end.size(), 1u);
  EXPECT_EQ(end[0].kind, Notification::Kind::summary);
  EXPECT_EQ(end[0].title, "rack1: 3 more alerts in the last 10 s");
  EXPECT_EQ(end[0].message, "not sent one by one (at most 2 per 10 s): sensor_tds raised x3");
  EXPECT_EQ(keys(r.on_event(raised(9, "sensor_ph"), at(10'001))),
            (std::vector<std::string>{"0:a9.raised"}));
}

TEST(AlertRules, QuietHoursHoldInfoAndWarningNeverCritical) {
  auto cfg = two_channels();
  cfg.quiet_hours = QuietHours{22 * 60, 7 * 60};  // spans midnight
  Rules r(cfg, "rack1");
  const int night = 23 * 60, early = 6 * 60 + 59, morning = 7 * 60;
  EXPECT_TRUE(r.quiet(at(0, night)));
  EXPECT_TRUE(r.quiet(at(0, early)));
  EXPECT_FALSE(r.quiet(at(0, morning)));
  EXPECT_FALSE(r.quiet(at(0, 12 * 60)));
  // Critical goes out at night.
  EXPECT_EQ(r.on_event(raised(1, "link_down"), at(0, night)).size(), 2u);
  // A warning waits for the morning.
  EXPECT_TRUE(r.on_event(raised(2, "probe_worn"), at(kMin, night)).empty());
  // A warning that came and went during the night is dropped, raise and clear.
  EXPECT_TRUE(r.on_event(raised(3, "readings_unsettled"), at(2 * kMin, night)).empty());
  EXPECT_TRUE(r.on_event(cleared(3, "readings_unsettled"), at(3 * kMin, night)).empty());
  EXPECT_EQ(r.held(), 3u);
  EXPECT_TRUE(r.tick(at(4 * kMin, early)).empty());
  EXPECT_EQ(keys(r.tick(at(8 * kHour, morning))), (std::vector<std::string>{"0:a2.raised"}));
  EXPECT_EQ(r.held(), 0u);
}

TEST(AlertRules, NoQuietHoursWhenStartEqualsEnd) {
  auto cfg = two_channels();
  cfg.quiet_hours = QuietHours{6 * 60, 6 * 60};
  Rules r(cfg, "rack1");
  EXPECT_FALSE(r.quiet(at(0, 6 * 60)));
}

}  // namespace
}  // namespace hydro::alerts

namespace hydro::alerts {
namespace {

// A reload: the open alarm stays (no second raise, its clear still goes
// out), a kept channel keeps its throttle hour and held alerts by name, a
// new channel gets alerts from now on, a removed one's held alerts go.
TEST(AlertRules, ReconfigureKeepsOpenAlarmsAndChannelStateByName) {
  AlertsConfig cfg = two_channels();  // all, pager (critical)
  cfg.throttle_per_hour = 2;
  cfg.quiet_hours = QuietHours{22 * 60, 7 * 60};
  Rules rules(cfg, "rack1");
  EXPECT_EQ(keys(rules.on_event(raised(1, "sensor_ph"), at(0))),
            (std::vector<std::string>{"0:a1.raised", "1:a1.raised"}));
  EXPECT_EQ(keys(rules.on_event(raised(2, "sensor_temperature"), at(1, 23 * 60))).size(), 0u);
  EXPECT_EQ(rules.held(), 1u);  // a warning, held on "all" by quiet hours
  AlertsConfig next = cfg;
  next.channels = {channel("phone"), channel("all")};  // pager gone, phone new, all moved
  rules.reconfigure(next);
  EXPECT_EQ(rules.held(), 1u);
  EXPECT_TRUE(rules.on_event(raised(1, "sensor_ph"), at(2)).empty());  // the same alarm
  // "all" had 1 of 2 in its hour: one more passes, the next is held back
  // (a fresh hour would pass it); "phone" starts its own.
  EXPECT_EQ(keys(rules.on_event(cleared(1, "sensor_ph"), at(3))),
            (std::vector<std::string>{"0:a1.cleared", "1:a1.cleared"}));
  EXPECT_EQ(keys(rules.on_event(raised(3, "link_down"), at(4))),
            (std::vector<std::string>{"0:a3.raised"}));
  // Quiet hours end: the held warning comes out on "all" (now index 1),
  // into its full hour, and so into its summary.
  EXPECT_TRUE(rules.tick(at(5, 8 * 60)).empty());
  EXPECT_EQ(rules.held(), 0u);
  const auto summary = rules.tick(at(kHour + 10));
  EXPECT_EQ(keys(summary), (std::vector<std::string>{"1:summary." + std::to_string(kT0)}));
  ASSERT_EQ(summary.size(), 1u);
  EXPECT_NE(summary[0].message.find("link_down raised x1"), std::string::npos) << summary[0].message;
  EXPECT_NE(summary[0].message.find("sensor_temperature raised x1"), std::string::npos)
      << summary[0].message;
}

}  // namespace
}  // namespace hydro::alerts
