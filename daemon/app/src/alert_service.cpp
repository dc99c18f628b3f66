#include "alert_service.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <utility>

namespace hydro::app {

using json = nlohmann::json;

AlertService::AlertService(const alerts::AlertsConfig& cfg, const std::string& reservoir,
                           const std::string& state_dir, Post post, OnRejected on_rejected,
                           alerts::Delivery::BlynkSend blynk, DigestSources digest)
    : cfg_(cfg),
      reservoir_(reservoir),
      digest_(std::move(digest)),
      post_(std::move(post)),
      rules_(cfg, reservoir) {
  delivery_ = std::make_unique<alerts::Delivery>(
      cfg, reservoir, state_dir + "/alerts-outbox.sqlite", alerts::Delivery::Options{},
      [post = post_, on_rejected = std::move(on_rejected)](
          const std::string& ch, const std::string& why) { post([=] { on_rejected(ch, why); }); },
      std::move(blynk));
}

AlertService::~AlertService() = default;

std::string AlertService::channel_alarm(const std::string& channel) {
  return "alert_channel_" + channel;
}

alerts::Time AlertService::time_of(const core::Now& n) {
  const std::int64_t local_s = n.wall_ms / 1000 + n.utc_offset_s;
  const std::int64_t day_s = ((local_s % 86400) + 86400) % 86400;
  return {n.wall_ms, static_cast<int>(day_s / 60)};
}

void AlertService::restore(const core::PersistentState& state, const core::Now& n) {
  std::vector<alerts::OpenAlarm> open;
  for (const auto& a : state.alarms)
    open.push_back({a.id, a.code, a.message, a.raised_at_ms, a.acked});
  delivery_->submit(rules_.restore(open, time_of(n)));
}

void AlertService::on_event(const json& event, const core::Now& n) {
  const auto type = event.value("type", "");
  alerts::AlarmEvent e;
  if (type == "alarm_raised")
    e.kind = alerts::AlarmEvent::Kind::raised;
  else if (type == "alarm_cleared")
    e.kind = alerts::AlarmEvent::Kind::cleared;
  else
    return;
  e.alarm_id = event.value("alarm_id", std::int64_t{0});
  e.code = event.value("code", "");
  e.message = event.value("message", "");
  delivery_->submit(rules_.on_event(e, time_of(n)));
}

void AlertService::tick(const core::PersistentState& state, const core::Now& n) {
  last_now_ = n;
  const auto t = time_of(n);
  for (const auto& a : state.alarms)
    if (a.acked) rules_.on_event({alerts::AlarmEvent::Kind::acked, a.id, a.code, ""}, t);
  delivery_->submit(rules_.tick(t));
  start_digest(n);
}

// Once a day at digest.at (and at a start after it: the outbox keeps one
// digest a day per channel, so a restart does not send it twice).
void AlertService::start_digest(const core::Now& n) {
  if (!cfg_.digest || digest_running_) return;
  const auto today = alerts::local_day(n.wall_ms, n.utc_offset_s);
  if (!alerts::digest_due(cfg_.digest->at_min, today, time_of(n).local_minute, digest_done_))
    return;
  digest_done_ = today;
  const auto day = alerts::previous(today);
  history::HistoryQuery q;
  q.since_ms = alerts::day_start_ms(day, n.utc_offset_s);
  q.until_ms = alerts::day_start_ms(today, n.utc_offset_s);
  q.kinds = {"doses", "readings"};
  q.bucket_ms = 60'000;  // a day is 1440 rows
  digest_running_ = true;
  const bool queued = digest_.query(
      q, [this, post = post_, alive = std::weak_ptr<bool>(alive_), day](json result,
                                                                        std::string error) {
        // On the query worker: the rows are read here, not on the loop.
        auto in = error.empty() ? digest_rows(result) : alerts::DigestInput{};
        post([this, alive, day, in = std::move(in), error = std::move(error)]() mutable {
          if (!alive.expired()) finish_digest(day, std::move(in), error);
        });
      });
  if (!queued) {
    // Not lost: the next tick asks again.
    digest_done_.reset();
    digest_running_ = false;
    spdlog::warn("alerts: the digest of {} waits: the history's query queue is full", day.str());
  }
}

void AlertService::finish_digest(const alerts::Day& day, alerts::DigestInput in,
                                 const std::string& error) {
  digest_running_ = false;
  if (!error.empty()) {
    spdlog::error("alerts: no digest of {}: {}", day.str(), error);
    return;
  }
  in.day = day;
  in.band = digest_.band();
  in.bottles = digest_.bottles();
  const auto summary = alerts::summarize(in);
  delivery_->submit(rules_.digest(day, alerts::digest_title(reservoir_, day),
                                  alerts::digest_message(in, summary), time_of(last_now_)));
}

alerts::DigestInput AlertService::digest_rows(const json& history) {
  alerts::DigestInput in;
  const auto number = [](const json& row, const char* key) -> std::optional<double> {
    const auto it = row.find(key);
    if (it == row.end() || !it->is_number()) return std::nullopt;
    return it->get<double>();
  };
  for (const auto& d : history.value("doses", json::array())) {
    const auto state = d.value("state", "");
    if (state != "done" && state != "sent" && state != "interrupted") continue;
    in.doses.push_back({d.value("pump", "?"), d.value("pulse_ms", 0), number(d, "volume_ml")});
  }
  for (const auto& r : history.value("readings", json::array()))
    in.readings.push_back({number(r, "ph"), number(r, "tds_ppm")});
  return in;
}

namespace {

json null_if(bool absent, json v) { return absent ? json() : std::move(v); }

json channel_json(const alerts::ChannelStatus& s) {
  return {{"name", s.name},
          {"type", alerts::to_string(s.type)},
          {"last_success_ms", null_if(s.last_success_ms == 0, s.last_success_ms)},
          {"last_error", null_if(s.last_error.empty(), s.last_error)},
          {"last_error_ms", null_if(s.last_error_ms == 0, s.last_error_ms)},
          {"queued", s.queued},
          {"sent", s.sent},
          {"dropped", s.dropped},
          {"rejected", s.rejected}};
}

json row_json(const alerts::OutboxRow& r) {
  return {{"channel", r.channel},
          {"key", r.n.key},
          {"kind", alerts::to_string(r.n.kind)},
          {"code", null_if(r.n.code.empty(), r.n.code)},
          {"severity", alerts::to_string(r.n.severity)},
          {"title", r.n.title},
          {"state", r.state},
          {"attempts", r.attempts},
          {"created_ms", r.n.created_ms},
          {"next_try_ms", null_if(r.state != "queued", r.next_try_ms)},
          {"done_ms", null_if(r.done_ms == 0, r.done_ms)},
          {"last_error", null_if(r.last_error.empty(), r.last_error)}};
}

json rows_json(const std::vector<alerts::OutboxRow>& rows) {
  json out = json::array();
  for (const auto& r : rows) out.push_back(row_json(r));
  return out;
}

}  // namespace

std::vector<std::string> AlertService::reconfigure(const alerts::AlertsConfig& cfg) {
  std::vector<std::string> changed;
  for (const auto& old : cfg_.channels)
    if (std::none_of(cfg.channels.begin(), cfg.channels.end(),
                     [&](const alerts::ChannelConfig& c) { return c == old; }))
      changed.push_back(old.name);
  cfg_ = cfg;
  rules_.reconfigure(cfg);
  delivery_->reconfigure(cfg);
  return changed;
}

json AlertService::status_json() const {
  json channels = json::array();
  for (const auto& s : delivery_->status()) channels.push_back(channel_json(s));
  return {{"channels", std::move(channels)}, {"held", rules_.held()}};
}

json AlertService::listing_json() const {
  const auto l = delivery_->listing();
  json channels = json::array();
  for (const auto& s : l.channels) channels.push_back(channel_json(s));
  return {{"channels", std::move(channels)},
          {"held", rules_.held()},
          {"recent", rows_json(l.recent)},
          {"queued", rows_json(l.queued)},
          {"last_test", last_test_}};
}

AlertService::TestStart AlertService::test(const std::optional<std::string>& channel,
                                           TestDone done) {
  TestStart start;
  std::vector<alerts::ChannelConfig> targets;
  std::string names;
  for (const auto& c : cfg_.channels) {
    names += (names.empty() ? "" : ", ") + c.name;
    if (!channel || *channel == c.name) {
      targets.push_back(c);
      start.channels.push_back(c.name);
    }
  }
  if (targets.empty()) {
    start.refused = "no alert channel \"" + channel.value_or("") + "\" (configured: " + names + ")";
    return start;
  }
  if (testing_) {
    start.refused = "a test is still running; try again when it has answered";
    return start;
  }
  testing_ = true;
  delivery_->test(std::move(targets), [this, post = post_, alive = std::weak_ptr<bool>(alive_),
                                       done = std::move(done)](std::vector<alerts::TestResult> rs) {
    json channels = json::array();
    bool all = true;
    for (const auto& r : rs) {
      all = all && r.result.outcome == alerts::SendResult::Outcome::accepted;
      channels.push_back({{"name", r.channel},
                          {"type", alerts::to_string(r.type)},
                          {"outcome", alerts::to_string(r.result.outcome)},
                          {"detail", r.result.detail},
                          {"elapsed_ms", r.elapsed_ms}});
    }
    json result = {{"channels", std::move(channels)},
                   {"all_accepted", all},
                   {"at_ms", std::chrono::duration_cast<std::chrono::milliseconds>(
                                 std::chrono::system_clock::now().time_since_epoch())
                                 .count()}};
    post([this, alive, done, result = std::move(result)] {
      if (alive.expired()) return;
      testing_ = false;
      last_test_ = result;
      if (done) done(result);
    });
  });
  return start;
}

}  // namespace hydro::app
