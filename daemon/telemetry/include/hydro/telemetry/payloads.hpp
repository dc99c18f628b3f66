#pragma once
// Pure payload builders and parsers for the MQTT and Blynk sides: JSON in,
// JSON or topics out, no I/O. Telemetry (the edge) wires them to the broker.
#include "hydro/config/telemetry.hpp"

#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace hydro::telemetry {

struct Publication {
  std::string topic;
  std::string payload;  // empty + retained removes a retained message (stale discovery)
};

// Topics under <prefix>/<device_id>/ (see docs/mqtt.md).
struct Topics {
  explicit Topics(const MqttConfig& c);
  std::string base, state, event, availability, cmd, cmd_result, ha_dose_prefix, ha_dose_amount_cmd,
      ha_dose_amount_state, ha_ack, ha_status;
};

// Every Home Assistant discovery config (retained). Command entities are
// published only when commands are enabled; otherwise their config topics get
// an empty payload so Home Assistant removes them. sw_version and support_url
// go into the device and origin ("o") blocks.
std::vector<Publication> ha_discovery(const MqttConfig& c, std::string_view sw_version,
                                      std::string_view support_url);

// Whether `next` differs from `prev` enough to publish before the interval:
// any discrete field (pumps, cycle, paused, alarms, link up, band, profile) or a reading moved
// by more than its threshold (pH 0.05, TDS 10 ppm, 0.5 °C, 0.5 L).
bool significant_change(const nlohmann::json& prev, const nlohmann::json& next);

// Blynk `batch_ds` payload: datastream -> value for every mapped pointer that
// resolves to a number, boolean or string. Booleans go as 0/1, or as
// true/false to a datastream of type boolean (which takes nothing else).
// Unknown values (null) are left out so a dashboard keeps its last value
// rather than showing 0.
nlohmann::json blynk_batch(const nlohmann::json& state,
                           const std::map<std::string, BlynkDatastream>& datastreams);

// The command a write to a Blynk control datastream stands for, in the socket
// schema (it is then validated like any MQTT command). nullopt + error when the
// payload is not a number.
struct DownlinkCommand {
  std::optional<nlohmann::json> request;
  std::string error;
};
DownlinkCommand blynk_downlink_command(const BlynkControl& control, std::string_view datastream,
                                       std::string_view payload);

// `downlink/redirect` payload ("mqtts://host:port", "host:port" or "host") to
// a paho URL; keeps TLS from the current URL when the payload has no scheme.
std::optional<std::string> parse_redirect(std::string_view payload, bool current_tls,
                                          int default_port);

}  // namespace hydro::telemetry
