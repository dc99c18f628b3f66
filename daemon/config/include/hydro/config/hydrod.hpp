#pragma once
// hydrod's whole configuration: one JSON file, composed of every owner's
// section parser. Parsing never half-applies: either every section is valid
// and a complete HydrodConfig comes out, or the caller gets every error.
#include <sys/types.h>

#include <nlohmann/json.hpp>

#include <optional>
#include <string>

#include "hydro/common/config_reader.hpp"
#include "hydro/core/config.hpp"
#include "hydro/fis/fis.hpp"
#include "hydro/config/alerts.hpp"
#include "hydro/config/history.hpp"
#include "hydro/config/serial.hpp"
#include "hydro/config/telemetry.hpp"

#include <memory>

namespace hydro::app {

struct SocketConfig {
  std::string path = "/run/hydroctl/hydrod.sock";
  mode_t mode = 0660;            // never grants access to "other": the socket doses
  std::string group;             // empty: keep the daemon's group
  int max_clients = 16;
  int idle_timeout_s = 30;       // a client silent this long is disconnected
  int line_timeout_s = 5;        // a request line must end this long after its first byte
  std::size_t max_queued_bytes = 4u << 20;  // replies waiting for a slow reader
  bool operator==(const SocketConfig&) const = default;
};

enum class LogTarget { console, journal };

struct LogConfig {
  std::string level = "info";    // trace|debug|info|warn|error
  LogTarget target = LogTarget::console;
};

// How often hydrod asks the firmware for a reading. Not part of `sensors`
// (CORE) because it is the edge's timer, not a conversion rule.
struct SamplingConfig {
  double interval_s = 2.0;
  int read_samples = 9;  // READ n: the firmware's median over n ADC samples
};

struct AppConfig {
  std::string state_dir = "/var/lib/hydroctl";
  SocketConfig socket;
  LogConfig log;
  SamplingConfig sampling;
};

// Reads the APP-owned root keys: state_dir, socket, log, sampling.
AppConfig parse_app_config(config::ObjectReader& root, config::Issues& issues);

struct HydrodConfig {
  AppConfig app;
  std::shared_ptr<const fis::DosingFis> fis;  // never null in a parsed config
  link::LinkConfig serial;
  core::ControllerConfig controller;
  history::HistoryConfig history;
  telemetry::TelemetryConfig telemetry;
  alerts::AlertsConfig alerts;  // no channels: no alerts
};

// nullopt when `issues` has errors; every section is checked even after the
// first error, so all mistakes are reported together.
std::optional<HydrodConfig> parse_config(const nlohmann::json& root, config::Issues& issues);
// Loads (with // comments) and parses a file. A file that cannot be read or
// is not JSON is reported as an error at path "(file)".
std::optional<HydrodConfig> parse_config_file(const std::string& file, config::Issues& issues);

}  // namespace hydro::app
