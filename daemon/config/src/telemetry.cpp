#include "hydro/config/telemetry.hpp"

#include "hydro/common/limits.hpp"
#include "hydro/config/secret.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <regex>
#include <sstream>

namespace hydro::telemetry {
namespace {

using hydro::config::ObjectReader;

// Accepts tcp:// mqtt:// ssl:// mqtts:// and returns the form paho expects.
std::string parse_url(ObjectReader& r, std::string_view key, std::string fallback,
                      bool& tls) {
  std::string url = r.string(key, fallback, false);
  if (url.size() > kMaxBrokerUrlLength) {
    r.error(key, "is " + std::to_string(url.size()) + " characters long; a broker URL has at most " +
                     std::to_string(kMaxBrokerUrlLength));
    return fallback;
  }
  static const std::regex re(R"(^(tcp|mqtt|ssl|mqtts)://([A-Za-z0-9.\-]+|\[[0-9A-Fa-f:]+\]):([0-9]{1,5})$)");
  std::smatch m;
  if (!std::regex_match(url, m, re) || std::stoi(m[3].str()) == 0 ||
      std::stoi(m[3].str()) > 65535) {
    r.error(key, "must look like mqtt://host:port or mqtts://host:port, got \"" + url + "\"");
    return fallback;
  }
  const std::string scheme = m[1].str();
  tls = scheme == "ssl" || scheme == "mqtts";
  return std::string(tls ? "ssl" : "tcp") + "://" + m[2].str() + ":" + m[3].str();
}

void check_readable(ObjectReader& r, std::string_view key, const std::string& file) {
  if (file.empty()) return;
  std::ifstream in(file);
  if (!in) r.error(key, "cannot read \"" + file + "\": " + std::strerror(errno));
}

TlsConfig parse_tls(ObjectReader r, bool enabled) {
  TlsConfig t;
  t.enabled = enabled;
  t.ca_file = r.string("ca_file", "");
  t.cert_file = r.string("cert_file", "");
  t.key_file = r.string("key_file", "");
  t.insecure = r.boolean("insecure", false);
  check_readable(r, "ca_file", t.ca_file);
  check_readable(r, "cert_file", t.cert_file);
  check_readable(r, "key_file", t.key_file);
  if (t.cert_file.empty() != t.key_file.empty())
    r.error(t.cert_file.empty() ? "key_file" : "cert_file",
            "cert_file and key_file must be given together");
  if (!enabled && r.present() && (!t.ca_file.empty() || !t.cert_file.empty()))
    r.error("ca_file", "TLS files given but the url is not ssl:// or mqtts://");
  r.finish();
  return t;
}

// A secret inline (`key`) or in a file (`file_key`) that only the service may
// read. The secret itself never appears in an error message.
std::string parse_secret(ObjectReader& r, std::string_view key, std::string_view file_key) {
  std::string inline_value = r.string(key, "");
  const std::string file = r.string(file_key, "");
  if (file.empty()) return inline_value;
  if (!inline_value.empty()) {
    r.error(file_key, std::string("give either ") + std::string(key) + " or " +
                          std::string(file_key) + ", not both");
    return {};
  }
  return hydro::config::read_secret_file(r, file_key, file);
}

bool valid_topic_level(const std::string& s) {
  static const std::regex re("^[A-Za-z0-9_\\-]{1,64}$");
  return std::regex_match(s, re);
}

void parse_connection_common(ObjectReader& r, ConnectionConfig& c) {
  c.keepalive_s = static_cast<int>(r.integer("keepalive_s", c.keepalive_s, 5, 3600));
  c.reconnect_min_s = static_cast<int>(r.integer("reconnect_min_s", c.reconnect_min_s, 1, 3600));
  c.reconnect_max_s = static_cast<int>(r.integer("reconnect_max_s", c.reconnect_max_s, 1, 3600));
  if (c.reconnect_max_s < c.reconnect_min_s)
    r.error("reconnect_max_s", "must not be less than reconnect_min_s");
}

MqttConfig parse_mqtt(ObjectReader r) {
  MqttConfig m;
  m.enabled = r.boolean("enabled", false);
  bool tls = false;
  m.connection.url = parse_url(r, "url", "tcp://localhost:1883", tls);
  m.device_id = r.string("device_id", m.device_id, false);
  if (!valid_topic_level(m.device_id))
    r.error("device_id", "must be 1-64 characters of A-Z a-z 0-9 _ -, got \"" + m.device_id + "\"");
  m.topic_prefix = r.string("topic_prefix", m.topic_prefix, false);
  if (m.topic_prefix.find_first_of("+#") != std::string::npos || m.topic_prefix.front() == '/' ||
      m.topic_prefix.back() == '/')
    r.error("topic_prefix", "must not contain + or # nor start or end with /");
  m.connection.client_id = r.string("client_id", "hydroctl-" + m.device_id, false);
  m.connection.username = r.string("username", "");
  m.connection.password = parse_secret(r, "password", "password_file");
  if (!m.connection.password.empty() && m.connection.username.empty())
    r.error("username", "is required when a password is given");
  m.connection.tls = parse_tls(r.object("tls"), tls);
  parse_connection_common(r, m.connection);
  m.state_interval_s = static_cast<int>(r.integer("state_interval_s", m.state_interval_s, 1, 86400));
  m.state_min_interval_s =
      static_cast<int>(r.integer("state_min_interval_s", m.state_min_interval_s, 0, 3600));
  m.max_buffered_events =
      static_cast<int>(r.integer("max_buffered_events", m.max_buffered_events, 10, 1000000));
  m.commands_enabled = r.boolean("commands_enabled", false);
  m.max_command_age_s = r.number("max_command_age_s", m.max_command_age_s, 1, 3600);
  m.max_dose_ms =
      static_cast<int>(r.integer("max_dose_ms", m.max_dose_ms, 1, limits::kMaxManualDoseMs));
  m.max_dose_ml = r.number("max_dose_ml", m.max_dose_ml, 0.01, 10000);

  ObjectReader ha = r.object("homeassistant");
  auto& h = m.homeassistant;
  h.enabled = ha.boolean("enabled", true);
  h.discovery_prefix = ha.string("discovery_prefix", h.discovery_prefix, false);
  h.device_name = ha.string("device_name", "hydroctl " + m.device_id, false);
  h.dose_unit = ha.choice("dose_unit", h.dose_unit, {"ms", "ml"});
  const double max = h.dose_unit == "ms" ? m.max_dose_ms : m.max_dose_ml;
  h.dose_default = ha.number("dose_default", std::min(h.dose_unit == "ms" ? 1000.0 : 5.0, max),
                             h.dose_unit == "ms" ? 1 : 0.01, max);
  ha.finish();
  r.finish();
  return m;
}

BlynkControl parse_control(ObjectReader r) {
  BlynkControl c;
  const std::string kind = r.choice("command", "", {"pause", "dose_ms", "dose_ml", "ack"});
  if (!r.has("command")) r.error("command", "is required");
  if (kind == "dose_ms") c.kind = BlynkControl::Kind::dose_ms;
  else if (kind == "dose_ml") c.kind = BlynkControl::Kind::dose_ml;
  else if (kind == "ack") c.kind = BlynkControl::Kind::ack;
  if (c.kind == BlynkControl::Kind::dose_ms || c.kind == BlynkControl::Kind::dose_ml) {
    c.pump = r.choice("pump", "", {"ph_up", "ph_down", "ab_mix"});
    if (!r.has("pump")) r.error("pump", "is required for " + kind);
  }
  r.finish();
  return c;
}

// A datastream is a JSON pointer ("/ph"), or {"pointer": "/paused", "type":
// "boolean"} for a Blynk Boolean datastream.
std::optional<BlynkDatastream> parse_datastream(ObjectReader& ds, const std::string& name,
                                                const nlohmann::json& v) {
  BlynkDatastream d;
  if (v.is_object()) {
    ObjectReader o = ds.object(name);
    d.pointer = o.string("pointer", "", false);
    if (!o.has("pointer")) o.error("pointer", "is required");
    if (o.choice("type", "auto", {"auto", "boolean"}) == "boolean")
      d.type = BlynkDatastream::Type::boolean;
    o.finish();
    if (d.pointer.empty()) return std::nullopt;
    if (d.pointer.front() != '/') {
      o.error("pointer", "must be a JSON pointer into the state, e.g. \"/paused\"");
      return std::nullopt;
    }
    return d;
  }
  // Not a string or empty: the reader has reported it.
  d.pointer = ds.string(name, "", false);
  if (d.pointer.empty()) return std::nullopt;
  if (d.pointer.front() != '/') {
    ds.error(name, "must be a JSON pointer into the state, e.g. \"/ph\", or {\"pointer\": \"/paused\", \"type\": \"boolean\"}");
    return std::nullopt;
  }
  return d;
}

BlynkConfig parse_blynk(ObjectReader r) {
  BlynkConfig b;
  b.enabled = r.boolean("enabled", false);
  bool tls = false;
  b.connection.url = parse_url(r, "url", "mqtts://blynk.cloud:8883", tls);
  b.connection.client_id = r.string("client_id", "");
  b.connection.username = "device";
  b.connection.password = parse_secret(r, "auth_token", "auth_token_file");
  if (b.enabled && b.connection.password.empty())
    r.error("auth_token", "is required when blynk is enabled (or give auth_token_file)");
  b.connection.tls = parse_tls(r.object("tls"), tls);
  b.connection.keepalive_s = kBlynkKeepaliveS;
  parse_connection_common(r, b.connection);
  b.template_id = r.string("template_id", "");
  b.interval_s = static_cast<int>(r.integer("interval_s", b.interval_s, 1, 86400));
  b.max_messages_per_s = r.number("max_messages_per_s", b.max_messages_per_s, 0.1, 100);
  b.sync_window_s = r.number("sync_window_s", b.sync_window_s, 0, 60);

  static const std::regex ds_re("^[A-Za-z0-9_\\-]{1,64}$");
  if (ObjectReader ds = r.object("datastreams"); ds.present()) {
    for (const auto& [name, v] : r.raw("datastreams")->items()) {
      if (!std::regex_match(name, ds_re)) {
        ds.error(name, "datastream names are 1-64 characters of A-Z a-z 0-9 _ -");
        continue;
      }
      if (auto d = parse_datastream(ds, name, v)) b.datastreams[name] = std::move(*d);
    }
    ds.finish();
  } else {
    for (const char* name : {"ph", "tds_ppm", "temperature_c", "volume_l", "alarm_active", "paused"})
      b.datastreams[name] = {std::string("/") + name};
  }
  if (ObjectReader ctl = r.object("controls"); ctl.present()) {
    for (const auto& [name, v] : r.raw("controls")->items()) {
      if (!std::regex_match(name, ds_re))
        ctl.error(name, "datastream names are 1-64 characters of A-Z a-z 0-9 _ -");
      b.controls[name] = parse_control(ctl.object(name));
    }
    ctl.finish();
  }
  r.finish();
  return b;
}

}  // namespace

TelemetryConfig parse_telemetry_config(hydro::config::ObjectReader mqtt,
                                       hydro::config::ObjectReader blynk,
                                       hydro::config::Issues& /*issues*/) {
  // The readers carry the Issues they report to.
  TelemetryConfig c;
  c.mqtt = parse_mqtt(std::move(mqtt));
  c.blynk = parse_blynk(std::move(blynk));
  return c;
}

}  // namespace hydro::telemetry
