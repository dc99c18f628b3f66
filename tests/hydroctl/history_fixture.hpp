#pragma once
// A test server answering `history` and `status` from a real SQLite history
// file written by hydro::history, as hydrod does, and the hour of history the
// plot and --db tests read.
#include <fstream>
#include <memory>
#include <future>
#include <optional>
#include <utility>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "hydro/history/history.hpp"
#include "hydro/history/query_worker.hpp"
#include "test_server.hpp"

namespace hydro::cli::test {

constexpr std::int64_t kStart = kNow - 3'600'000;  // one hour of history

// One hour of a rack starting acid and lean, like the paper's runs: two pH Up
// steps (Fig. 11), AB mix doses raising TDS (Fig. 13), one top-up fill, and a
// sonar outage leaving a gap in the volume curve.
inline void record_a_session(history::History& h) {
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

// hydrod's two answers a plot needs: `history` through the daemon's own
// QueryWorker on its own connection to the file, and `status` with the band.
struct FakeHydrod {
  explicit FakeHydrod(const TempDir& dir)
      : store([] {
          history::HistoryConfig c;
          c.db_file = "history.sqlite";
          return c;
        }(), dir.file("")),
        server(dir.file("hydrod.sock"), [this](const json& req) { return answer(req); }) {}

  history::History store;
  history::QueryWorker worker{store.path(), 4};
  json status_band = {{"ph_min", 5.5}, {"ph_max", 6.5}, {"tds_min_ppm", 1050},
                      {"tds_max_ppm", 1400}, {"source", "config"}};
  TestServer server;

  std::optional<std::string> answer(const json& req) {
    if (req.value("cmd", "") == "status") return ok_reply(req, {{"band", status_band}});
    history::HistoryQuery q;
    try {
      q = history::parse_history_query(req, kNow);
    } catch (const std::invalid_argument& e) {
      return error_reply(req, "bad_request", e.what());
    }
    std::promise<std::pair<json, std::string>> done;
    worker.submit(q, [&](json result, std::string error) {
      done.set_value({std::move(result), std::move(error)});
    });
    auto [result, error] = done.get_future().get();
    if (!error.empty()) return error_reply(req, "internal", error);
    return ok_reply(req, result);
  }
};

struct HistoryFixture : ::testing::Test {
  TempDir dir;
  std::unique_ptr<FakeHydrod> hydrod = std::make_unique<FakeHydrod>(dir);
  history::History& store = hydrod->store;

  void SetUp() override {
    record_a_session(store);
    store.flush();
  }
  CliResult cli(const std::vector<std::string>& args, const char* tz = "UTC") {
    return run_cli(args, dir.file("hydrod.sock"), tz);
  }
};

inline std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::size_t start = 0;
  for (std::size_t nl; (nl = text.find("\r\n", start)) != std::string::npos; start = nl + 2) {
    out.push_back(text.substr(start, nl - start));
  }
  return out;
}

inline std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace hydro::cli::test
