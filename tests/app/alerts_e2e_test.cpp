// Alerts end to end: real hydrod against the real firmware in mega-sim, a
// pH probe pulled out by fault injection, real webhook and ntfy receivers
// (tests/alerts/http_receiver.py) on loopback.
//  - The receiver is down (nothing listens: connection refused) for
//    HYDRO_ALERTS_OUTAGE_S seconds (default 8, the figure is 60:
//    HYDRO_ALERTS_OUTAGE_S=60 ctest -R AlertsEndToEnd.AlarmArrivesOnce),
//    hydrod is killed with SIGKILL half way and restarted; the sensor_ph
//    alert arrives exactly once after the receiver returns, with code,
//    severity and reservoir.
//  - A receiver answering 401 raises the channel's alarm in hydrod's status
//    and stops being tried; the `alerts` and `alerts_test` commands report
//    what each channel really did; the channel's token is in no log line,
//    no status, no reply and no history row.
//  - A flood: mega-sim's pH and TDS probes and the sonar pulled out and put
//    back, cycle after cycle, as fast as hydrod's sampling can see it; the
//    webhook gets at most the throttle's count per window and one summary
//    naming how many were held back, and together they account for every
//    raise and clear in hydrod's history.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>

#include "e2e_rig.hpp"
#include "receivers.hpp"

namespace hydro::apptest {
namespace {

namespace at = hydro::alerts::test;

std::vector<json> bodies(const at::HttpReceiver& rx, int status, const std::string& kind,
                         const std::string& code) {
  std::vector<json> out;
  for (const auto& r : rx.requests()) {
    auto body = json::parse(r["body"].get<std::string>());
    if (r["status"] == status && body["kind"] == kind && body.value("code", "") == code) {
      body["t_ms"] = r["t_ms"];
      out.push_back(std::move(body));
    }
  }
  return out;
}

// hydrod as rack7 with these alert channels (and the keys `more` beside them).
json rack7(json channels, json more = json::object()) {
  more["channels"] = std::move(channels);
  return {{"mqtt", {{"device_id", "rack7"}}}, {"alerts", std::move(more)}};
}

std::chrono::seconds outage() {
  const char* env = std::getenv("HYDRO_ALERTS_OUTAGE_S");
  return std::chrono::seconds(env != nullptr ? std::atoi(env) : 8);
}

const json* channel(const json& channels, const std::string& name) {
  for (const auto& c : channels)
    if (c["name"] == name) return &c;
  return nullptr;
}

TEST(AlertsEndToEnd, AlarmArrivesOnceThroughAnOutageAndAKill) {
  at::Dir dir;
  at::HttpReceiver rx(dir);
  const int port = rx.port();
  rx.stop();  // down: nothing listens
  Rig rig(start_sim({"--ph", "6.0", "--tds-ppm", "1200"}));
  rig.sim().control({{"cmd", "fault"}, {"ph_probe", "disconnected"}});
  const json patch = rack7({{{"type", "webhook"}, {"url", rx.url("/hook")}}});
  const auto down_at = std::chrono::steady_clock::now();
  auto& d = rig.start_hydrod(patch);
  json last;
  ASSERT_TRUE(d.wait_for(
      [](const json& s) {
        return s.contains("alerts") && s["alerts"]["channels"][0]["last_error"].is_string();
      },
      30s, &last))
      << last.dump(2);
  EXPECT_TRUE(has_alarm(last, "sensor_ph"));
  EXPECT_EQ(last["alerts"]["channels"][0]["queued"], 1);
  std::this_thread::sleep_until(down_at + outage() / 2);
  d.signal(SIGKILL);
  auto& again = rig.start_hydrod(patch);
  std::this_thread::sleep_until(down_at + outage());
  rx.start(port);
  const auto back_at = std::chrono::steady_clock::now();
  // The next try comes after the backoff reached in the outage (doubling
  // from 1 s): about the outage again at most.
  ASSERT_TRUE(at::eventually([&] { return !bodies(rx, 200, "raised", "sensor_ph").empty(); },
                             outage() + 20s));
  std::printf("outage %llds with a SIGKILL: delivered %.1f s after the receiver returned\n",
              static_cast<long long>(outage().count()),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - back_at).count());
  ASSERT_TRUE(again.wait_for(
      [](const json& s) { return s["alerts"]["channels"][0]["queued"] == 0; }, 10s, &last))
      << last.dump(2);
  std::this_thread::sleep_for(2s);
  const auto raised = bodies(rx, 200, "raised", "sensor_ph");
  ASSERT_EQ(raised.size(), 1u);
  EXPECT_EQ(raised[0]["reservoir"], "rack7");
  EXPECT_EQ(raised[0]["severity"], "critical");
  rig.stop_hydrod();
}

TEST(AlertsEndToEnd, RejectedChannelAlarmsAndTheCommandsTellTheTruth) {
  at::Dir hook_dir, phone_dir;
  at::HttpReceiver hook(hook_dir), phone(phone_dir);
  phone.mode("401");
  const std::string token = "tk_e2e_secret_5f3a91";
  const auto token_file = (phone_dir / "ntfy-token").string();
  {
    std::ofstream(token_file) << token << "\n";
  }
  ::chmod(token_file.c_str(), 0600);
  Rig rig(start_sim({"--ph", "6.0", "--tds-ppm", "1200"}));
  const json patch =
      rack7({{{"type", "webhook"}, {"name", "hook"}, {"url", hook.url("/hook")}},
             {{"type", "ntfy"}, {"name", "phone"}, {"url", phone.url()}, {"topic", "rack7"},
              {"token_file", token_file}}});
  auto& d = rig.start_hydrod(patch);
  rig.sim().control({{"cmd", "fault"}, {"ph_probe", "disconnected"}});
  json last;
  ASSERT_TRUE(d.wait_for(
      [](const json& s) { return has_alarm(s, "sensor_ph") && has_alarm(s, "alert_channel_phone"); },
      30s, &last))
      << last.dump(2);
  ASSERT_TRUE(at::eventually([&] { return !bodies(hook, 200, "raised", "sensor_ph").empty(); }));
  // Raised (the core's event) to the receiver's 200, on loopback.
  const auto b = bodies(hook, 200, "raised", "sensor_ph").at(0);
  std::printf("alarm raised to receiver 200: %lld ms\n",
              static_cast<long long>(b["t_ms"].get<std::int64_t>() - b["created_ms"].get<std::int64_t>()));
  std::this_thread::sleep_for(1500ms);  // the 1 s backoff, and more: no retry
  EXPECT_EQ(phone.requests().size(), 1u);

  const auto listing = d.request({{"cmd", "alerts"}});
  ASSERT_EQ(listing["ok"], true) << listing.dump(2);
  const auto& l = listing["result"];
  const auto* ph = channel(l["channels"], "phone");
  ASSERT_NE(ph, nullptr) << l.dump(2);
  EXPECT_EQ((*ph)["rejected"], true);
  EXPECT_EQ((*ph)["last_error"], "HTTP 401");
  EXPECT_EQ((*ph)["queued"], 2);  // sensor_ph, and its own alert_channel_phone
  bool queued_seen = false;
  for (const auto& row : l["queued"])
    queued_seen = queued_seen || (row["channel"] == "phone" && row["code"] == "sensor_ph");
  EXPECT_TRUE(queued_seen) << l.dump(2);
  bool sent_seen = false;
  for (const auto& row : l["recent"])
    sent_seen = sent_seen || (row["channel"] == "hook" && row["state"] == "sent");
  EXPECT_TRUE(sent_seen) << l.dump(2);

  const auto started = std::chrono::steady_clock::now();
  const auto test = d.request({{"cmd", "alerts_test"}});
  std::printf("alerts_test answered in %.0f ms\n",
              std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started)
                  .count());
  ASSERT_EQ(test["ok"], true) << test.dump(2);
  const auto& t = test["result"];
  EXPECT_EQ(t["all_accepted"], false);
  ASSERT_NE(channel(t["channels"], "hook"), nullptr) << t.dump(2);
  EXPECT_EQ((*channel(t["channels"], "hook"))["outcome"], "accepted");
  EXPECT_EQ((*channel(t["channels"], "phone"))["outcome"], "rejected");
  EXPECT_EQ((*channel(t["channels"], "phone"))["detail"], "HTTP 401");
  EXPECT_EQ(bodies(hook, 200, "test", "").size(), 1u);
  EXPECT_EQ(phone.requests().back()["headers"]["Authorization"], "Bearer " + token);
  const auto one = d.request({{"cmd", "alerts_test"}, {"channel", "hook"}});
  ASSERT_EQ(one["ok"], true) << one.dump(2);
  EXPECT_EQ(one["result"]["channels"].size(), 1u);
  EXPECT_EQ(one["result"]["all_accepted"], true);
  const auto unknown = d.request({{"cmd", "alerts_test"}, {"channel", "pager"}});
  EXPECT_EQ(unknown["ok"], false);
  EXPECT_NE(unknown.dump().find("configured: hook, phone"), std::string::npos) << unknown.dump();

  // The token was sent (above) and is nowhere hydrod shows or keeps.
  const auto status = d.status();
  const auto again = d.request({{"cmd", "alerts"}});
  const auto alarms = d.request({{"cmd", "history"}, {"kinds", {"alarms", "events"}}});
  const fs::path db = d.db_path();
  rig.stop_hydrod();
  const auto state = db.parent_path();
  for (const auto& [what, text] :
       {std::pair{"status", status.dump()}, {"alerts", again.dump()}, {"history", alarms.dump()},
        {"alerts_test", test.dump()}, {"log", read_file(state.parent_path() / "hydrod.log")},
        {"history.sqlite", read_file(db) + read_file(db.string() + "-wal")},
        {"outbox", read_file(state / "alerts-outbox.sqlite") +
                       read_file((state / "alerts-outbox.sqlite-wal").string())}}) {
    EXPECT_EQ(text.find(token), std::string::npos) << what << " holds the token";
  }
  EXPECT_NE(read_file(state.parent_path() / "hydrod.log").find("alert test to phone"),
            std::string::npos);
}

// A reload mends a channel that answered 401: its queued alerts go out under
// the new URL, once, and its alert_channel_<name> alarm clears; the other
// channel goes on as it was.
TEST(AlertsEndToEnd, AReloadMendsARejectedChannelAndKeepsItsQueue) {
  at::Dir hook_dir, bad_dir, good_dir;
  at::HttpReceiver hook(hook_dir), bad(bad_dir), good(good_dir);
  bad.mode("401");
  Rig rig(start_sim({"--ph", "6.0", "--tds-ppm", "1200"}));
  const json patch =
      rack7({{{"type", "webhook"}, {"name", "hook"}, {"url", hook.url("/hook")}},
             {{"type", "webhook"}, {"name", "phone"}, {"url", bad.url("/hook")}}});
  auto& d = rig.start_hydrod(patch);
  rig.sim().control({{"cmd", "fault"}, {"ph_probe", "disconnected"}});
  json last;
  ASSERT_TRUE(d.wait_for([](const json& s) { return has_alarm(s, "alert_channel_phone"); }, 30s,
                         &last))
      << last.dump(2);
  auto cfg = d.config();
  cfg["alerts"]["channels"][1]["url"] = good.url("/hook");
  d.write_config(cfg.dump(2));
  const auto reload = d.request({{"cmd", "reload"}});
  ASSERT_EQ(reload["ok"], true) << reload.dump(2);
  ASSERT_TRUE(at::eventually([&] { return !bodies(good, 200, "raised", "sensor_ph").empty(); }));
  ASSERT_TRUE(at::eventually(
      [&] { return !bodies(hook, 200, "cleared", "alert_channel_phone").empty(); }));
  ASSERT_TRUE(d.wait_for(
      [](const json& s) {
        const auto& c = s["alerts"]["channels"][1];
        return c["queued"] == 0 && c["rejected"] == false;
      },
      10s, &last))
      << last.dump(2);
  std::this_thread::sleep_for(1s);
  EXPECT_EQ(bodies(good, 200, "raised", "sensor_ph").size(), 1u);
  EXPECT_EQ(bodies(hook, 200, "raised", "sensor_ph").size(), 1u);
  EXPECT_EQ(bad.requests().size(), 1u);
  EXPECT_EQ(read_file(fs::path(d.db_path()).parent_path().parent_path() / "hydrod.log")
                .find("take effect after a restart"),
            std::string::npos);
  rig.stop_hydrod();
}

int env_int(const char* name, int fallback) {
  const char* env = std::getenv(name);
  return env != nullptr ? std::atoi(env) : fallback;
}

// The flood through the real alarm path: mega-sim's fault injection, hydrod
// sampling every 0.2 s (its fastest), a fault and its clear after one sample
// each. That path allows about 3 codes x 2 events a cycle of 2 samples, so
// the 1,000 raises and clears of the issue take about a minute and a half:
// HYDRO_ALERTS_FLOOD_CYCLES=167 for them by hand; CI floods 16 cycles (96),
// about 6 s, within one window of 8 s. Every window is checked, so a flood
// longer than the window (a slow machine, or the by-hand run) checks the
// same rules; HYDRO_ALERTS_FLOOD_WINDOW_S sets the window (by hand: 167
// cycles in a window of 90 s are the 1,000 and one summary).
TEST(AlertsEndToEnd, AFloodGivesTheThrottlesCountAndOneSummaryAWindow) {
  const int cycles = env_int("HYDRO_ALERTS_FLOOD_CYCLES", 16);
  constexpr int kThrottle = 5;
  const std::int64_t kWindowS = env_int("HYDRO_ALERTS_FLOOD_WINDOW_S", 8);
  at::Dir dir;
  at::HttpReceiver rx(dir);
  Rig rig(start_sim({"--ph", "6.0", "--tds-ppm", "1200"}));
  json patch = rack7({{{"type", "webhook"}, {"url", rx.url("/hook")}}},
                     {{"throttle_per_hour", kThrottle}, {"throttle_window_s", kWindowS}});
  patch["sampling"] = {{"interval_s", 0.2}, {"read_samples", 1}};
  patch["sensors"] = {{"fault_after", 1}, {"clear_after", 1}};
  auto& d = rig.start_hydrod(patch);
  const char* const codes[] = {"sensor_ph", "sensor_tds", "sensor_volume"};
  auto count = [&](const json& s) {
    int n = 0;
    for (const char* c : codes) n += has_alarm(s, c);
    return n;
  };
  json last;
  ASSERT_TRUE(d.wait_for(
      [&](const json& s) {
        return count(s) == 0 && s["ph"].is_number() && s["volume_l"].is_number();
      },
      20s, &last))
      << last.dump(2);
  const auto flood_start = std::chrono::steady_clock::now();
  for (int i = 0; i < cycles; ++i) {
    rig.sim().control({{"cmd", "fault"},
                       {"ph_probe", "disconnected"},
                       {"tds_probe", "disconnected"},
                       {"sonar", "no_echo"}});
    ASSERT_TRUE(d.wait_for([&](const json& s) { return count(s) == 3; }, 10s, &last, 5ms))
        << i << "\n"
        << last.dump(2);
    rig.sim().control({{"cmd", "fault"}, {"ph_probe", "ok"}, {"tds_probe", "ok"}, {"sonar", "ok"}});
    ASSERT_TRUE(d.wait_for([&](const json& s) { return count(s) == 0; }, 10s, &last, 5ms))
        << i << "\n"
        << last.dump(2);
  }
  const double flood_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - flood_start).count();

  // Every raise and clear hydrod made, from its history.
  auto made = [&] {
    const auto h = d.request({{"cmd", "history"}, {"kinds", {"alarms"}}});
    int n = 0;
    for (const auto& a : h["result"]["alarms"]) n += 1 + !a["cleared_at"].is_null();
    return n;
  };
  // What reached the receiver, by throttle window: a window opens with the
  // first alert past the previous one's end (the rules' clock is the
  // alerts' created_ms), and its summary's id names its start.
  struct Window {
    std::int64_t start_ms = 0;
    int sent = 0;
    int held = -1;  // from its summary; -1: none
  };
  auto windows = [&] {
    std::vector<json> alerts, summaries;
    for (const auto& r : rx.requests()) {
      auto b = json::parse(r["body"].get<std::string>());
      (b["kind"] == "summary" ? summaries : alerts).push_back(std::move(b));
    }
    std::sort(alerts.begin(), alerts.end(), [](const json& a, const json& b) {
      return a["created_ms"].get<std::int64_t>() < b["created_ms"].get<std::int64_t>();
    });
    std::vector<Window> out;
    for (const auto& a : alerts) {
      const auto t = a["created_ms"].get<std::int64_t>();
      if (out.empty() || t - out.back().start_ms >= kWindowS * 1000) out.push_back({t, 0, -1});
      ++out.back().sent;
    }
    for (const auto& s : summaries) {
      const auto id = s["id"].get<std::string>();
      const auto title = s["title"].get<std::string>();
      // "rack7: 81 more alerts in the last 8 s"
      const std::string tail = " more alerts in the last " + std::to_string(kWindowS) + " s";
      int held = -1;
      if (title.starts_with("rack7: ") && title.ends_with(tail))
        held = std::atoi(title.c_str() + 7);
      EXPECT_GT(held, 0) << title;
      // The message names each code and kind held back; they add up.
      const auto text = s["message"].get<std::string>();
      int named = 0;
      for (auto at = text.find(" x"); at != std::string::npos; at = text.find(" x", at + 2))
        named += std::atoi(text.c_str() + at + 2);
      EXPECT_EQ(named, held) << text;
      auto w = std::find_if(out.begin(), out.end(), [&](const Window& x) {
        return id == "summary." + std::to_string(x.start_ms);
      });
      EXPECT_NE(w, out.end()) << id << " opens no window the alerts show";
      if (w != out.end()) {
        EXPECT_EQ(w->held, -1) << id << " twice";
        w->held = held;
      }
    }
    return out;
  };
  auto accounted = [&](const std::vector<Window>& ws) {
    int n = 0;
    for (const auto& w : ws) n += w.sent + std::max(w.held, 0);
    return n;
  };
  // The last window's summary comes at its end (the tick after it).
  int total = 0;
  std::vector<Window> ws;
  ASSERT_TRUE(at::eventually(
      [&] {
        total = made();
        ws = windows();
        return !ws.empty() && ws.back().held >= 0 && accounted(ws) == total;
      },
      std::chrono::seconds(kWindowS + 10)))
      << "made " << total << ", accounted " << accounted(ws);
  int sent = 0, summaries = 0;
  for (const auto& w : ws) {
    EXPECT_LE(w.sent, kThrottle) << "window at " << w.start_ms;
    if (w.held >= 0) {
      EXPECT_EQ(w.sent, kThrottle)
          << "a window with a summary sent other than the throttle's count";
      EXPECT_GT(w.held, 0);
    }
    sent += w.sent;
    summaries += w.held >= 0;
  }
  std::printf(
      "flood: %d cycles in %.1f s, %d raises and clears -> %d alerts + %d summary "
      "(%zu windows of %lld s, throttle %d)\n",
      cycles, flood_s, total, sent, summaries, ws.size(), static_cast<long long>(kWindowS),
      kThrottle);
  EXPECT_GE(total, 6 * cycles);
  // Nothing trickles in after the summary.
  std::this_thread::sleep_for(1s);
  EXPECT_EQ(rx.requests().size(), static_cast<std::size_t>(sent + summaries));
  rig.stop_hydrod();
}

// The daily digest on real hydrod: due at once (at 00:00), about yesterday
// (an empty history: no doses, no readings, no bottle stated), and not
// sent again by a restart the same day.
TEST(AlertsEndToEnd, DailyDigestOnceADayAcrossARestart) {
  at::Dir dir;
  at::HttpReceiver rx(dir);
  Rig rig(start_sim({"--ph", "6.0", "--tds-ppm", "1200"}));
  const json patch = rack7({{{"type", "webhook"}, {"url", rx.url("/hook")}}},
                           {{"digest", {{"at", "00:00"}}}});
  rig.start_hydrod(patch);
  ASSERT_TRUE(at::eventually([&] { return bodies(rx, 200, "digest", "").size() == 1; }, 20s));
  const auto digest = bodies(rx, 200, "digest", "")[0];
  EXPECT_EQ(digest["severity"], "info");
  EXPECT_EQ(digest["id"].get<std::string>().rfind("digest.", 0), 0u) << digest.dump();
  const auto text = digest["message"].get<std::string>();
  EXPECT_NE(text.find(": none"), std::string::npos) << text;
  EXPECT_NE(text.find("pH no readings"), std::string::npos) << text;
  EXPECT_NE(text.find("Bottles: none stated"), std::string::npos) << text;
  rig.stop_hydrod();
  auto& again = rig.start_hydrod(patch);
  ASSERT_TRUE(again.wait_for(
      [](const json& s) { return s.contains("alerts") && s["alerts"]["channels"][0]["queued"] == 0; },
      10s));
  std::this_thread::sleep_for(2s);  // the digest was made again; the outbox keeps one
  EXPECT_EQ(bodies(rx, 200, "digest", "").size(), 1u);
  rig.stop_hydrod();
}

}  // namespace
}  // namespace hydro::apptest
