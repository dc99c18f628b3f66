#pragma once
// hydrod's telemetry edge: MQTT (state, events, availability, Home Assistant
// discovery, remote commands) and Blynk IoT, on the daemon's io_context.
// Nothing here can block or endanger control: network work happens on paho's
// threads, results are posted back, and every remote command is validated
// here and again by the daemon's dispatcher. Topics and payloads:
// docs/mqtt.md and docs/blynk.md.
#include "hydro/config/telemetry.hpp"

#include <utility>  // Boost 1.74 Asio in C++20 needs it first

#include <boost/asio/io_context.hpp>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>

namespace hydro::telemetry {

// The daemon's dispatcher. Called on the io_context thread with a request in
// the control socket schema ({"id","cmd",...}); returns the socket reply.
using CommandHandler = std::function<nlohmann::json(const nlohmann::json& request)>;

class Telemetry {
 public:
  // state_dir/mqtt holds the offline buffer (created 0700).
  Telemetry(boost::asio::io_context& io, TelemetryConfig config, std::filesystem::path state_dir,
            CommandHandler handler);
  ~Telemetry();
  Telemetry(const Telemetry&) = delete;
  Telemetry& operator=(const Telemetry&) = delete;

  void start();
  // The State JSON: kept as the latest; published on the interval, on a
  // significant change (at most every state_min_interval_s) and on connect.
  void publish_state(const nlohmann::json& state);
  // An Events JSON object (with its seq): published at once with QoS 1, or
  // buffered on disk while the broker is unreachable. With
  // mqtt.max_buffered_events unacknowledged it is not buffered but counted in
  // health().mqtt.dropped (drop-newest, docs/mqtt.md). True when MQTT took
  // it (sent, or in the on-disk buffer, which survives a kill).
  bool publish_event(const nlohmann::json& event);
  // Blynk's event/<code> with `description` as the payload (QoS 1): an
  // alert (docs/alerts.md). Published at once while Blynk is connected,
  // never queued here (the alert outbox keeps it and tries again): empty
  // when the connected broker took it, else why not.
  std::optional<std::string> publish_blynk_event(const std::string& code,
                                                 const std::string& description);
  // Publishes availability "offline" and disconnects (bounded, about 1 s).
  void stop();
  // {"mqtt":{enabled,connected,server,last_error,buffered,dropped,connects,commands_enabled},
  //  "blynk":{enabled,connected,server,last_error,last_command,last_diag,diag_not_logged,...},
  //  "commands":{accepted,rejected,last_error}}
  [[nodiscard]] nlohmann::json health() const;

 private:
  class Impl;
  std::shared_ptr<Impl> impl_;
};

}  // namespace hydro::telemetry
