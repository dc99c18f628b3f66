#include "hydro/config/instance.hpp"

#include <exception>

namespace hydro::app {

std::optional<HydrodConfig> parse_instance_config_file(const std::string& file,
                                                       const std::string& instance,
                                                       config::Issues& issues) {
  try {
    auto root = config::load_json_file(file);
    // Only a default: a device_id in the file wins, and anything malformed
    // is left for parse_config to name.
    if (root.is_object()) {
      auto& mqtt = root["mqtt"];
      if (mqtt.is_null()) mqtt = nlohmann::json::object();
      if (mqtt.is_object() && !mqtt.contains("device_id")) mqtt["device_id"] = instance;
    }
    return parse_config(root, issues);
  } catch (const std::exception& e) {
    issues.error("(file)", e.what());
    return std::nullopt;
  }
}

}  // namespace hydro::app
