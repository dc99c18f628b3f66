#include "hydro/telemetry/telemetry.hpp"

#include "hydro/common/json_text.hpp"
#include "hydro/common/reply.hpp"
#include "hydro/telemetry/blynk_diag.hpp"
#include "hydro/telemetry/command.hpp"
#include "hydro/telemetry/payloads.hpp"
#include "hydro/telemetry/retained.hpp"
#include "link.hpp"

#include <boost/asio/steady_timer.hpp>
#include <spdlog/spdlog.h>

#include <charconv>
#include <chrono>
#include <cmath>
#include <deque>

#ifndef HYDRO_VERSION
#error "HYDRO_VERSION must be defined by the build"
#endif
#ifndef HYDRO_SUPPORT_URL
#error "HYDRO_SUPPORT_URL must be defined by the build"
#endif

namespace hydro::telemetry {

using nlohmann::json;
using Clock = std::chrono::steady_clock;
using detail::Link;

// paho's own queue cap sits this far above the event bound, so the few
// non-event messages that can be queued with a full event buffer (a connect's
// availability and discovery burst, about 30, as many clears of an earlier
// run's retained topics after a device id change, and command replies) still fit.
constexpr int kNonEventHeadroom = 128;

class Telemetry::Impl : public std::enable_shared_from_this<Impl> {
 public:
  Impl(boost::asio::io_context& io, TelemetryConfig cfg, std::filesystem::path state_dir,
       CommandHandler handler)
      : io_(io),
        cfg_(std::move(cfg)),
        state_dir_(std::move(state_dir)),
        topics_(cfg_.mqtt),
        handler_(std::move(handler)),
        dose_amount_(cfg_.mqtt.homeassistant.dose_default),
        state_timer_(io),
        deferred_timer_(io),
        blynk_timer_(io),
        blynk_send_timer_(io) {}

  void start();
  void stop();
  void publish_state(const json& state);
  bool publish_event(const json& event);
  std::optional<std::string> publish_blynk_event(const std::string& code,
                                                 const std::string& description);
  json health() const;

 private:
  template <class F>
  auto guarded(F f) {
    return [w = weak_from_this(), f = std::move(f)](auto&&... args) {
      if (auto self = w.lock()) f(*self, std::forward<decltype(args)>(args)...);
    };
  }
  // MQTT side
  void mqtt_connected();
  void mqtt_message(const std::string& topic, const std::string& payload, bool retained);
  [[nodiscard]] std::vector<Publication> discovery() const;
  void clear_stale_retained(const std::vector<Publication>& discovery);
  bool refuse_stale(const json& id, const Delivery& delivery);
  void send_state();
  void arm_state_timer();
  void reply(const json& r);
  void ha_dose(const std::string& pump);
  void ha_dose_amount(const std::string& payload);
  void ha_ack();
  // Blynk side
  void blynk_connected();
  void blynk_message(const std::string& topic, const std::string& payload, bool retained);
  void blynk_diag(const std::string& payload);
  void blynk_enqueue(std::string topic, std::string payload);
  void blynk_drain();
  void arm_blynk_timer();
  // Both
  json execute(const CommandVerdict& v, const char* source);
  std::optional<std::string> stale(const Delivery& delivery, double sync_window_s) const;

  boost::asio::io_context& io_;
  TelemetryConfig cfg_;
  std::filesystem::path state_dir_;
  Topics topics_;
  CommandHandler handler_;
  double dose_amount_;

  std::shared_ptr<Link> mqtt_;
  json latest_state_;
  json published_state_;
  Clock::time_point published_at_{};
  bool deferred_ = false;
  boost::asio::steady_timer state_timer_;
  boost::asio::steady_timer deferred_timer_;
  CommandCounts commands_;
  RecentCommands recent_commands_;

  std::shared_ptr<Link> blynk_;
  boost::asio::steady_timer blynk_timer_;
  boost::asio::steady_timer blynk_send_timer_;
  std::deque<Publication> blynk_queue_;
  Clock::time_point blynk_next_send_{};
  Clock::time_point blynk_subscribed_at_{};
  bool blynk_draining_ = false;
  json blynk_last_command_;
  DiagLimiter blynk_diag_limiter_;
  json blynk_last_diag_;
};

void Telemetry::Impl::start() {
  if (cfg_.mqtt.enabled && !mqtt_) {
    Link::Options o;
    o.name = "mqtt";
    o.conn = cfg_.mqtt.connection;
    o.persist_dir = state_dir_ / "mqtt";
    o.buffer_limit = cfg_.mqtt.max_buffered_events;
    o.paho_limit = cfg_.mqtt.max_buffered_events + kNonEventHeadroom;
    o.will = mqtt::message(topics_.availability, "offline", 1, true);
    mqtt_ = Link::create(io_, std::move(o),
                         {guarded([](Impl& s) { s.mqtt_connected(); }),
                          guarded([](Impl& s, const std::string& t, const std::string& p,
                                     bool retained) { s.mqtt_message(t, p, retained); })});
    mqtt_->start();
    arm_state_timer();
  }
  if (cfg_.blynk.enabled && !blynk_) {
    Link::Options o;
    o.name = "blynk";
    o.conn = cfg_.blynk.connection;
    blynk_ = Link::create(io_, std::move(o),
                          {guarded([](Impl& s) { s.blynk_connected(); }),
                           guarded([](Impl& s, const std::string& t, const std::string& p,
                                      bool retained) { s.blynk_message(t, p, retained); })});
    blynk_->start();
    arm_blynk_timer();
  }
}

void Telemetry::Impl::stop() {
  state_timer_.cancel();
  deferred_timer_.cancel();
  blynk_timer_.cancel();
  blynk_send_timer_.cancel();
  if (mqtt_) mqtt_->stop(mqtt::message(topics_.availability, "offline", 1, true));
  if (blynk_) blynk_->stop();
}

// ---- MQTT ----

void Telemetry::Impl::mqtt_connected() {
  mqtt_->publish(topics_.availability, "online", 1, true);
  // Commands at QoS 0: the session is persistent (for the offline buffer),
  // and a QoS 1 subscription would have the broker queue a dose sent during
  // an outage and deliver it whenever hydrod comes back. A command is meant
  // now or not at all; the sender sees no reply on cmd/result and can resend.
  mqtt_->subscribe(topics_.cmd, 0);
  mqtt_->subscribe(topics_.ha_dose_prefix + "+", 0);
  mqtt_->subscribe(topics_.ha_dose_amount_cmd, 1);
  mqtt_->subscribe(topics_.ha_ack, 0);
  const std::vector<Publication> configs = discovery();
  clear_stale_retained(configs);
  if (cfg_.mqtt.homeassistant.enabled) {
    mqtt_->subscribe(topics_.ha_status, 1);
    for (const auto& p : configs) mqtt_->publish(p.topic, p.payload, 1, true);
    mqtt_->publish(topics_.ha_dose_amount_state, json_text::dump(dose_amount_), 1, true);
  }
  if (!latest_state_.is_null()) send_state();
}

std::vector<Publication> Telemetry::Impl::discovery() const {
  if (!cfg_.mqtt.homeassistant.enabled) return {};
  return ha_discovery(cfg_.mqtt, HYDRO_VERSION, HYDRO_SUPPORT_URL);
}

// Empties every retained topic an earlier run published and this one does
// not (another device id or discovery prefix, discovery turned off), then
// records this run's. Cleared before the record is replaced: a crash in
// between only clears them again next time. Runs at every connect, since
// the clears can only be sent to a broker.
void Telemetry::Impl::clear_stale_retained(const std::vector<Publication>& discovery) {
  const auto file = retained_record_path(state_dir_);
  const RetainedRecord before = load_retained_record(file);
  if (!before.error.empty())
    spdlog::warn("mqtt: {} {}; retained messages of earlier runs are not cleared (it is rewritten now)",
                 file.string(), before.error);
  const auto now = owned_retained_topics(cfg_.mqtt, discovery);
  const auto stale = stale_retained_topics(before.topics, now, discovery);
  for (const auto& topic : stale) mqtt_->publish(topic, "", 1, true);
  if (!stale.empty())
    spdlog::info("mqtt: cleared {} retained topics an earlier run published and this one does not "
                 "(device id, topic prefix or Home Assistant discovery changed), e.g. {}",
                 stale.size(), stale.front());
  if (before.topics != now || !before.error.empty())
    if (auto e = save_retained_record(file, now); !e.empty()) spdlog::warn("mqtt: {}", e);
}

namespace {
double seconds_since_epoch() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}
double steady_s() { return std::chrono::duration<double>(Clock::now().time_since_epoch()).count(); }
}  // namespace

// A retained command would run again at every restart and resubscribe; one
// stamped longer ago than max_command_age_s was meant for another moment, as
// is a Blynk write replayed at connect. The one guard of MQTT and Blynk.
std::optional<std::string> Telemetry::Impl::stale(const Delivery& delivery,
                                                  double sync_window_s) const {
  return command_staleness(delivery, seconds_since_epoch(),
                           Freshness{cfg_.mqtt.max_command_age_s, sync_window_s});
}

bool Telemetry::Impl::refuse_stale(const json& id, const Delivery& delivery) {
  const auto why = stale(delivery, 0);
  if (!why) return false;
  commands_.refused(*why);
  spdlog::warn("mqtt: refused command: {}", *why);
  reply(error_reply(id, "refused", *why));
  return true;
}

void Telemetry::Impl::mqtt_message(const std::string& topic, const std::string& payload,
                                   bool retained) {
  if (topic == topics_.ha_status) {
    if (payload == "online") {
      spdlog::info("mqtt: Home Assistant is online, re-sending discovery");
      for (const auto& p : discovery()) mqtt_->publish(p.topic, p.payload, 1, true);
      mqtt_->publish(topics_.ha_dose_amount_state, json_text::dump(dose_amount_), 1, true);
      if (!latest_state_.is_null()) send_state();
    }
    return;
  }
  if (topic == topics_.cmd) {
    const CommandVerdict v = validate_command_text(payload);
    if (refuse_stale(v.id, Delivery(retained, v.sent_at_s))) return;
    if (!cfg_.mqtt.commands_enabled) {
      commands_.refused("commands are disabled");
      reply(error_reply(v.id, "refused",
                        "MQTT commands are disabled (set mqtt.commands_enabled to true)"));
      return;
    }
    // QoS 1 is at least once: a command id seen lately is answered, not run again.
    if (v.ok()) {
      if (auto dup = recent_commands_.duplicate(v.id, steady_s())) {
        commands_.refused(dup->at("error").at("message").get<std::string>());
        spdlog::warn("mqtt: {}", (*dup)["error"]["message"].get<std::string>());
        reply(*dup);
        return;
      }
    }
    const json r = execute(v, "mqtt");
    if (v.ok()) recent_commands_.ran(v.id, r, steady_s());
    reply(r);
    return;
  }
  if (topic.rfind(topics_.ha_dose_prefix, 0) == 0) {
    const std::string pump = topic.substr(topics_.ha_dose_prefix.size());
    if (refuse_stale("ha-dose-" + std::string(json_text::utf8_prefix(pump, 16)),
                     Delivery(retained)))
      return;
    ha_dose(pump);
    return;
  }
  if (topic == topics_.ha_ack) {
    if (!refuse_stale("ha-ack", Delivery(retained))) ha_ack();
    return;
  }
  if (topic == topics_.ha_dose_amount_cmd) ha_dose_amount(payload);
}

// The acknowledge button: one `ack` per alarm of the last state not yet
// acknowledged, each validated and answered like any command.
void Telemetry::Impl::ha_ack() {
  if (!cfg_.mqtt.commands_enabled) {
    commands_.refused("commands are disabled");
    reply(error_reply("ha-ack", "refused",
                      "MQTT commands are disabled (set mqtt.commands_enabled to true)"));
    return;
  }
  std::vector<json> ids;
  if (latest_state_.is_object() && latest_state_.contains("alarms") &&
      latest_state_["alarms"].is_array())
    for (const auto& a : latest_state_["alarms"])
      if (a.is_object() && a.value("acked", true) == false && a.contains("id"))
        ids.push_back(a["id"]);
  if (ids.empty()) {
    reply({{"id", "ha-ack"}, {"ok", true}, {"result", {{"acked", json::array()}}}});
    return;
  }
  for (const auto& id : ids)
    reply(execute(validate_command(
                      {{"id", "ha-ack-" + json_text::dump(id)}, {"cmd", "ack"}, {"alarm_id", id}}),
                  "home assistant"));
}

void Telemetry::Impl::ha_dose(const std::string& pump) {
  const bool ms = cfg_.mqtt.homeassistant.dose_unit == "ms";
  json request = {{"id", "ha-dose-" + std::string(json_text::utf8_prefix(pump, 16))},
                  {"cmd", "dose"},
                  {"pump", pump}};
  if (ms) request["ms"] = static_cast<std::int64_t>(std::llround(dose_amount_));
  else request["ml"] = dose_amount_;
  const CommandVerdict v = validate_command(request);
  if (!cfg_.mqtt.commands_enabled) {
    commands_.refused("commands are disabled");
    reply(error_reply(v.id, "refused", "MQTT commands are disabled (set mqtt.commands_enabled to true)"));
    return;
  }
  reply(execute(v, "home assistant"));
}

void Telemetry::Impl::ha_dose_amount(const std::string& payload) {
  const bool ms = cfg_.mqtt.homeassistant.dose_unit == "ms";
  const double lo = ms ? 1 : 0.01;
  const double hi = ms ? cfg_.mqtt.max_dose_ms : cfg_.mqtt.max_dose_ml;
  double v = 0;
  const char* end = payload.data() + payload.size();
  auto [ptr, ec] = std::from_chars(payload.data(), end, v);
  const json id = "ha-dose-amount";
  if (payload.empty() || ec != std::errc() || ptr != end || !std::isfinite(v) || v < lo || v > hi) {
    reply(error_reply(id, "bad_request",
                      "dose amount must be a number within [" + json_text::dump(lo) + ", " +
                          json_text::dump(hi) + "]"));
    return;
  }
  dose_amount_ = v;
  mqtt_->publish(topics_.ha_dose_amount_state, json_text::dump(v), 1, true);
  reply({{"id", id}, {"ok", true}, {"result", {{"amount", v}, {"unit", ms ? "ms" : "ml"}}}});
}

void Telemetry::Impl::reply(const json& r) {
  if (mqtt_) mqtt_->publish(topics_.cmd_result, json_text::dump(r), 1, false);
}

json Telemetry::Impl::execute(const CommandVerdict& v, const char* source) {
  if (!v.ok()) {
    commands_.refused(v.error_message);
    spdlog::warn("{}: rejected command: {}", source, v.error_message);
    return error_reply(v.id, v.error_code, v.error_message);
  }
  json r;
  try {
    r = handler_ ? handler_(*v.request)
                 : error_reply(v.id, "internal", "no command handler installed");
  } catch (const std::exception& e) {
    r = error_reply(v.id, "internal", std::string("command failed: ") + e.what());
  }
  if (!r.is_object()) r = error_reply(v.id, "internal", "command handler returned no object");
  r["id"] = v.id;
  const bool ok = r.value("ok", false);
  commands_.answered(r);
  spdlog::info("{}: command {} -> {}", source, json_text::dump(v.request->value("cmd", json())),
               ok ? "ok" : json_text::dump(r));
  return r;
}

void Telemetry::Impl::publish_state(const json& state) {
  latest_state_ = state;
  if (!mqtt_ || !mqtt_->connected() || !significant_change(published_state_, state)) return;
  const auto min = std::chrono::seconds(cfg_.mqtt.state_min_interval_s);
  const auto now = Clock::now();
  if (now - published_at_ >= min) {
    send_state();
  } else if (!deferred_) {
    deferred_ = true;
    deferred_timer_.expires_at(published_at_ + min);
    deferred_timer_.async_wait(guarded([](Impl& s, const boost::system::error_code& ec) {
      if (!ec && s.deferred_) s.send_state();
    }));
  }
}

void Telemetry::Impl::send_state() {
  deferred_ = false;
  // State is retained and latest-wins, so it is never buffered offline: the
  // offline buffer is left entirely to events (see docs/mqtt.md).
  if (!mqtt_->connected()) return;
  mqtt_->publish(topics_.state, json_text::dump(latest_state_), 1, true);
  published_state_ = latest_state_;
  published_at_ = Clock::now();
}

void Telemetry::Impl::arm_state_timer() {
  state_timer_.expires_after(std::chrono::seconds(cfg_.mqtt.state_interval_s));
  state_timer_.async_wait(guarded([](Impl& s, const boost::system::error_code& ec) {
    if (ec) return;
    if (!s.latest_state_.is_null()) s.send_state();
    s.arm_state_timer();
  }));
}

bool Telemetry::Impl::publish_event(const json& event) {
  return mqtt_ && mqtt_->publish_bounded(topics_.event, json_text::dump(event));
}

// ---- Blynk ----

void Telemetry::Impl::blynk_connected() {
  blynk_->subscribe("downlink/#", 1);
  blynk_subscribed_at_ = Clock::now();
  const json info = {{"type", cfg_.blynk.template_id},
                     {"tmpl", cfg_.blynk.template_id},
                     {"ver", HYDRO_VERSION},
                     {"build", __DATE__ " " __TIME__},
                     {"rxbuff", kMaxCommandBytes}};
  blynk_enqueue("info/mcu", json_text::dump(info));
  if (!latest_state_.is_null())
    blynk_enqueue("batch_ds", json_text::dump(blynk_batch(latest_state_, cfg_.blynk.datastreams)));
}

void Telemetry::Impl::blynk_message(const std::string& topic, const std::string& payload,
                                    bool retained) {
  if (topic == "downlink/redirect") {
    const bool tls = cfg_.blynk.connection.url.rfind("ssl://", 0) == 0;
    if (auto url = parse_redirect(payload, tls, 8883)) blynk_->redirect(*url);
    else
      blynk_->set_error("ignored downlink/redirect with unusable server \"" +
                        json_text::printable(payload, 64) + "\"");
    return;
  }
  if (topic == "downlink/diag") {
    blynk_diag(payload);
    return;
  }
  static const std::string ds_prefix = "downlink/ds/";
  if (topic.rfind(ds_prefix, 0) != 0) return;  // ping, reboot, ...: nothing to do for a daemon
  const std::string name = topic.substr(ds_prefix.size());
  auto it = cfg_.blynk.controls.find(name);
  if (it == cfg_.blynk.controls.end()) {
    spdlog::debug("blynk: write to unmapped datastream {} ignored", json_text::printable(name, 64));
    return;
  }
  const DownlinkCommand dc = blynk_downlink_command(it->second, name, payload);
  const auto since = std::chrono::duration<double>(Clock::now() - blynk_subscribed_at_).count();
  json r;
  if (auto why = stale(Delivery(retained, std::nullopt, since), cfg_.blynk.sync_window_s)) {
    commands_.refused(*why);
    spdlog::warn("blynk: refused write to {}: {}", name, *why);
    r = error_reply("blynk-" + name, "refused", *why);
  } else if (!dc.request) {
    commands_.refused(dc.error);
    spdlog::warn("blynk: rejected command: {}", dc.error);
    r = error_reply("blynk-" + name, "bad_request", dc.error);
  } else {
    r = execute(validate_command(*dc.request), "blynk");
  }
  blynk_last_command_ = {{"datastream", name}, {"reply", r}};
}

void Telemetry::Impl::blynk_diag(const std::string& payload) {
  const BlynkDiag d = parse_blynk_diag(payload);
  blynk_last_diag_ = {{"level", level_name(d.level)}, {"text", d.text}};
  const auto v = blynk_diag_limiter_.admit(steady_s());
  if (!v.log) return;
  const auto level = d.level == BlynkDiag::Level::error  ? spdlog::level::err
                     : d.level == BlynkDiag::Level::info ? spdlog::level::info
                                                         : spdlog::level::warn;
  if (v.suppressed_before > 0)
    spdlog::log(level, "blynk: server diagnostic ({}): {} ({} more not logged: at most {} per {} s)",
                level_name(d.level), d.text, v.suppressed_before, kDiagBurst, kDiagWindowS);
  else
    spdlog::log(level, "blynk: server diagnostic ({}): {}", level_name(d.level), d.text);
}

void Telemetry::Impl::blynk_enqueue(std::string topic, std::string payload) {
  for (auto& p : blynk_queue_)
    if (p.topic == topic) {
      p.payload = std::move(payload);  // latest value wins
      return;
    }
  blynk_queue_.push_back({std::move(topic), std::move(payload)});
  blynk_drain();
}

// Sends queued messages no faster than max_messages_per_s.
void Telemetry::Impl::blynk_drain() {
  if (blynk_draining_) return;
  while (!blynk_queue_.empty() && blynk_->connected()) {
    const auto now = Clock::now();
    if (now < blynk_next_send_) {
      blynk_draining_ = true;
      blynk_send_timer_.expires_at(blynk_next_send_);
      blynk_send_timer_.async_wait(guarded([](Impl& s, const boost::system::error_code& ec) {
        s.blynk_draining_ = false;
        if (!ec) s.blynk_drain();
      }));
      return;
    }
    const Publication p = std::move(blynk_queue_.front());
    blynk_queue_.pop_front();
    if (!blynk_->publish(p.topic, p.payload, 1, false)) break;
    blynk_next_send_ = now + std::chrono::duration_cast<Clock::duration>(
                                 std::chrono::duration<double>(1.0 / cfg_.blynk.max_messages_per_s));
  }
}

std::optional<std::string> Telemetry::Impl::publish_blynk_event(const std::string& code,
                                                                const std::string& description) {
  if (!blynk_) return "blynk is not enabled";
  if (!blynk_->connected()) return "Blynk is not connected";
  if (!blynk_->publish("event/" + code, description, 1, false)) {
    const json why = blynk_->health()["last_error"];
    return "Blynk publish failed: " + (why.is_string() ? why.get<std::string>() : "?");
  }
  return std::nullopt;
}

void Telemetry::Impl::arm_blynk_timer() {
  blynk_timer_.expires_after(std::chrono::seconds(cfg_.blynk.interval_s));
  blynk_timer_.async_wait(guarded([](Impl& s, const boost::system::error_code& ec) {
    if (ec) return;
    if (!s.latest_state_.is_null())
      s.blynk_enqueue("batch_ds",
                      json_text::dump(blynk_batch(s.latest_state_, s.cfg_.blynk.datastreams)));
    s.arm_blynk_timer();
  }));
}

json Telemetry::Impl::health() const {
  json m = mqtt_ ? mqtt_->health() : json::object();
  m["enabled"] = cfg_.mqtt.enabled;
  m["commands_enabled"] = cfg_.mqtt.commands_enabled;
  json b = blynk_ ? blynk_->health() : json::object();
  b["enabled"] = cfg_.blynk.enabled;
  b["last_command"] = blynk_last_command_;
  b["last_diag"] = blynk_last_diag_;
  b["diag_not_logged"] = blynk_diag_limiter_.suppressed_total();
  // Commands from MQTT, Home Assistant and Blynk share one pipeline and one count.
  return {{"mqtt", m}, {"blynk", b}, {"commands", commands_.health()}};
}

// ---- facade ----

Telemetry::Telemetry(boost::asio::io_context& io, TelemetryConfig config,
                     std::filesystem::path state_dir, CommandHandler handler)
    : impl_(std::make_shared<Impl>(io, std::move(config), std::move(state_dir),
                                   std::move(handler))) {}
Telemetry::~Telemetry() { impl_->stop(); }
void Telemetry::start() { impl_->start(); }
void Telemetry::stop() { impl_->stop(); }
void Telemetry::publish_state(const json& state) { impl_->publish_state(state); }
bool Telemetry::publish_event(const json& event) { return impl_->publish_event(event); }
std::optional<std::string> Telemetry::publish_blynk_event(const std::string& code,
                                                          const std::string& description) {
  return impl_->publish_blynk_event(code, description);
}
json Telemetry::health() const { return impl_->health(); }

}  // namespace hydro::telemetry
