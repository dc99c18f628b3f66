#include "hydro/app/reload.hpp"

#include "hydro/app/instance.hpp"

namespace hydro::app {

std::optional<HydrodConfig> load_config(const std::string& file, const Overrides& overrides,
                                        config::Issues& issues) {
  auto cfg = overrides.instance ? parse_instance_config_file(file, *overrides.instance, issues)
                                : parse_config_file(file, issues);
  if (!cfg) return cfg;
  if (overrides.state_dir) cfg->app.state_dir = *overrides.state_dir;
  if (overrides.socket_path) cfg->app.socket.path = *overrides.socket_path;
  if (overrides.port) cfg->serial.port = link::PortSelector{*overrides.port, std::nullopt};
  return cfg;
}

std::vector<std::string> restart_only_changes(const HydrodConfig& running,
                                              const HydrodConfig& fresh) {
  std::vector<std::string> changed;
  auto check = [&](bool same, const char* key) {
    if (!same) changed.emplace_back(key);
  };
  check(running.app.state_dir == fresh.app.state_dir, "state_dir");
  check(running.app.socket == fresh.app.socket, "socket");
  check(running.serial == fresh.serial, "serial");
  check(running.history == fresh.history, "history");
  check(running.telemetry.mqtt == fresh.telemetry.mqtt, "mqtt");
  check(running.telemetry.blynk == fresh.telemetry.blynk, "blynk");
  return changed;
}

Reload prepare_reload(const std::string& file, const Overrides& overrides,
                      const HydrodConfig& running) {
  Reload r;
  config::Issues issues;
  r.config = load_config(file, overrides, issues);
  if (!r.config) {
    for (const auto& e : issues.errors()) r.errors.push_back(e.str());
    return r;
  }
  r.restart_only = restart_only_changes(running, *r.config);
  return r;
}

void take_reloadable(HydrodConfig& running, const HydrodConfig& fresh) {
  running.fis = fresh.fis;
  running.controller = fresh.controller;
  running.app.log = fresh.app.log;
  running.app.sampling = fresh.app.sampling;
  running.alerts = fresh.alerts;  // the daemon hands it to its alert service
}

}  // namespace hydro::app
