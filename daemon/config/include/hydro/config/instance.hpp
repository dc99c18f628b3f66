#pragma once
// The config hydrod@NAME (`hydrod --instance NAME`) runs on: unless the file
// sets one, mqtt.device_id is NAME, so two instances on one broker keep their
// own client ids and topics. Here, beside the composed parser, so hydrod and
// `hydroctl config check` apply the same default (hydroctl links hydro_config,
// never the daemon's hydro_app).
#include <optional>
#include <string>

#include "hydro/config/hydrod.hpp"

namespace hydro::app {

// parse_config_file with mqtt.device_id defaulting to `instance`.
std::optional<HydrodConfig> parse_instance_config_file(const std::string& file,
                                                       const std::string& instance,
                                                       config::Issues& issues);

}  // namespace hydro::app
