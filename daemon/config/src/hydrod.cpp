#include "hydro/config/hydrod.hpp"

#include <stdexcept>

namespace hydro::app {

namespace {

// "0660" -> 0660. Octal text, as in chmod, because that is how admins think
// of modes; a JSON number 660 would silently mean something else.
std::optional<mode_t> parse_mode(const std::string& text) {
  if (text.empty() || text.size() > 4) return std::nullopt;
  mode_t mode = 0;
  for (char c : text) {
    if (c < '0' || c > '7') return std::nullopt;
    mode = static_cast<mode_t>(mode * 8u + static_cast<mode_t>(c - '0'));
  }
  return mode;
}

std::string absolute_path(config::ObjectReader& reader, std::string_view key,
                          std::string fallback) {
  auto value = reader.string(key, fallback, /*allow_empty=*/false);
  if (value.front() != '/') {
    // Relative paths would depend on the daemon's working directory, which
    // is "/" under systemd and the shell's anywhere else.
    reader.error(key, "must be an absolute path, got \"" + value + "\"");
    return fallback;
  }
  return value;
}

SocketConfig parse_socket(config::ObjectReader reader) {
  SocketConfig cfg;
  cfg.path = absolute_path(reader, "path", cfg.path);
  if (cfg.path.size() >= 108) reader.error("path", "must be shorter than 108 bytes (sun_path)");
  const auto mode_text = reader.string("mode", "0660");
  if (auto mode = parse_mode(mode_text); !mode) {
    reader.error("mode", "must be an octal mode such as \"0660\", got \"" + mode_text + "\"");
  } else if ((*mode & 0007) != 0) {
    reader.error("mode", "must not grant access to others (anyone could dose); use a group");
  } else if ((*mode & 0600) != 0600) {
    reader.error("mode", "must let the owner read and write (0600 at least)");
  } else {
    cfg.mode = *mode;
  }
  cfg.group = reader.string("group", "");
  cfg.max_clients = static_cast<int>(reader.integer("max_clients", cfg.max_clients, 1, 256));
  cfg.idle_timeout_s =
      static_cast<int>(reader.integer("idle_timeout_s", cfg.idle_timeout_s, 1, 86400));
  cfg.line_timeout_s =
      static_cast<int>(reader.integer("line_timeout_s", cfg.line_timeout_s, 1, 3600));
  reader.finish();
  return cfg;
}

LogConfig parse_log(config::ObjectReader reader) {
  LogConfig cfg;
  cfg.level = reader.choice("level", cfg.level, {"trace", "debug", "info", "warn", "error"});
  cfg.target = reader.choice("target", "console", {"console", "journal"}) == "journal"
                   ? LogTarget::journal
                   : LogTarget::console;
  reader.finish();
  return cfg;
}

SamplingConfig parse_sampling(config::ObjectReader reader) {
  SamplingConfig cfg;
  cfg.interval_s = reader.number("interval_s", cfg.interval_s, 0.2, 3600);
  cfg.read_samples = static_cast<int>(reader.integer("read_samples", cfg.read_samples, 1, 15));
  reader.finish();
  return cfg;
}

}  // namespace

AppConfig parse_app_config(config::ObjectReader& root, config::Issues&) {
  AppConfig cfg;
  cfg.state_dir = absolute_path(root, "state_dir", cfg.state_dir);
  cfg.socket = parse_socket(root.object("socket"));
  cfg.log = parse_log(root.object("log"));
  cfg.sampling = parse_sampling(root.object("sampling"));
  return cfg;
}

std::optional<HydrodConfig> parse_config(const nlohmann::json& json, config::Issues& issues) {
  config::ObjectReader root(&json, "", issues);
  HydrodConfig cfg;
  cfg.app = parse_app_config(root, issues);
  // The FIS parser takes the raw section; object() marks the key as read and
  // reports a non-object once, so the FIS then falls back to its default.
  const auto* fis_json = root.raw("fis");
  root.object("fis");
  if (auto fis = fis::parse_dosing_fis(fis_json != nullptr && fis_json->is_object() ? fis_json
                                                                                   : nullptr,
                                       "fis", issues))
    cfg.fis = std::make_shared<const fis::DosingFis>(std::move(*fis));
  cfg.serial = link::parse_link_config(root.object("serial"), issues);
  cfg.controller = core::parse_controller_config(root, issues);
  cfg.history = history::parse_history_config(root.object("history"), issues);
  cfg.telemetry =
      telemetry::parse_telemetry_config(root.object("mqtt"), root.object("blynk"), issues);
  cfg.alerts = alerts::parse_alerts_config(root.object("alerts"), issues);
  for (std::size_t i = 0; i < cfg.alerts.channels.size(); ++i)
    if (cfg.alerts.channels[i].type == alerts::ChannelType::blynk && !cfg.telemetry.blynk.enabled)
      issues.error(config::join(config::index("alerts.channels", i), "type"),
                   "blynk alerts are sent through the Blynk link: it needs blynk.enabled "
                   "(docs/blynk.md)");
  root.finish();
  if (!issues.ok() || !cfg.fis) return std::nullopt;
  return cfg;
}

std::optional<HydrodConfig> parse_config_file(const std::string& file, config::Issues& issues) {
  // Total: whatever the file holds, the caller gets issues, never an
  // exception. At startup an escaped exception would exit 134 (systemd
  // restarts it) instead of 78; on SIGHUP it would kill a running daemon.
  try {
    return parse_config(config::load_json_file(file), issues);
  } catch (const std::exception& e) {
    issues.error("(file)", e.what());
    return std::nullopt;
  }
}

}  // namespace hydro::app
