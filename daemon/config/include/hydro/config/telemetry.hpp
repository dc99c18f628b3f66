#pragma once
// Telemetry configuration: the root keys `mqtt` and `blynk` of hydrod's config
// file, parsed into plain structs. Both are disabled by default; the schema and
// defaults are documented in docs/mqtt.md and docs/blynk.md.
#include "hydro/common/config_reader.hpp"

#include <cstdint>
#include <cstddef>
#include <map>
#include <optional>
#include <string>

namespace hydro::telemetry {

struct TlsConfig {
  bool enabled = false;        // implied by an ssl:// or mqtts:// url
  std::string ca_file;         // empty: the system trust store
  std::string cert_file;       // optional client certificate (PEM)
  std::string key_file;        // its private key (PEM); required with cert_file
  bool insecure = false;       // skip the server hostname/certificate check (never by default)
  bool operator==(const TlsConfig&) const = default;
};

// Longest broker URL accepted (config url, Blynk downlink/redirect): a host
// name has at most 253 characters. Checked before the URL regex, because
// libstdc++'s std::regex recurses once per character and a long string
// (100 KB) overflows the stack.
inline constexpr std::size_t kMaxBrokerUrlLength = 300;

// Broker connection shared by the MQTT and the Blynk side.
struct ConnectionConfig {
  std::string url;             // paho form: tcp://host:port or ssl://host:port
  std::string client_id;
  std::string username;
  std::string password;        // secret: never logged
  TlsConfig tls;
  int keepalive_s = 30;
  int reconnect_min_s = 1;
  int reconnect_max_s = 60;
  bool operator==(const ConnectionConfig&) const = default;
};

struct HomeAssistantConfig {
  bool enabled = true;
  std::string discovery_prefix = "homeassistant";
  std::string device_name;             // default "hydroctl <device_id>"
  std::string dose_unit = "ms";        // unit of the manual-dose number entity: ms | ml
  double dose_default = 1000;          // initial value of that number entity
  bool operator==(const HomeAssistantConfig&) const = default;
};

struct MqttConfig {
  bool enabled = false;
  ConnectionConfig connection;
  std::string topic_prefix = "hydroctl";
  std::string device_id = "rack1";
  int state_interval_s = 300;          // the paper sends every 5 minutes
  int state_min_interval_s = 5;        // change-triggered publications at most this often
  int max_buffered_events = 10000;     // offline buffer bound (see docs/mqtt.md)
  bool commands_enabled = false;
  int max_dose_ms = 60000;             // remote commands beyond these are rejected before
  double max_dose_ml = 100;            // the daemon's own caps even see them
  double max_command_age_s = 10;       // a command stamped longer ago ("ts") is refused
  HomeAssistantConfig homeassistant;

  [[nodiscard]] std::string base_topic() const { return topic_prefix + "/" + device_id; }
  bool operator==(const MqttConfig&) const = default;
};

// A Blynk control datastream and the command its writes become.
struct BlynkControl {
  enum class Kind { pause, dose_ms, dose_ml, ack } kind = Kind::pause;
  std::string pump;  // dose_ms / dose_ml only
  bool operator==(const BlynkControl&) const = default;
};

// A datastream hydrod sends: where its value is in the State JSON and how a
// boolean goes over the wire. Blynk wants the JSON type to match the
// datastream's data type (true/false for Boolean, a number for Integer,
// Double and Enum), and dashboards made before Boolean existed use 0/1.
struct BlynkDatastream {
  std::string pointer;  // JSON pointer into the State JSON ("/ph", "/today/ph_up/ml")
  enum class Type { automatic, boolean } type = Type::automatic;  // config "auto" | "boolean"
  bool operator==(const BlynkDatastream&) const = default;
};

// Blynk's recommended keep-alive (its libraries use 45 s): long enough for a
// cellular link, short enough that the dashboard shows a dead device soon.
// MQTT's own default stays ConnectionConfig's 30 s.
inline constexpr int kBlynkKeepaliveS = 45;

struct BlynkConfig {
  bool enabled = false;
  ConnectionConfig connection;         // user "device", password = auth token; keepalive 45 s
  std::string template_id;
  int interval_s = 300;
  double max_messages_per_s = 10;      // Blynk throttles devices that send faster
  // Control writes this soon after (re)connecting are not run: Blynk replays
  // stored datastream values then (its state sync), and a dose is not a state.
  double sync_window_s = 5;
  std::map<std::string, BlynkDatastream> datastreams;  // datastream name -> source
  std::map<std::string, BlynkControl> controls;  // datastream name -> command
  bool operator==(const BlynkConfig&) const = default;
};

struct TelemetryConfig {
  MqttConfig mqtt;
  BlynkConfig blynk;
};

TelemetryConfig parse_telemetry_config(hydro::config::ObjectReader mqtt,
                                       hydro::config::ObjectReader blynk,
                                       hydro::config::Issues& issues);

}  // namespace hydro::telemetry
