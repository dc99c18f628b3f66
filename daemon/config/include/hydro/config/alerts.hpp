#pragma once
// The root key `alerts` (docs/alerts.md) parsed into hydro::alerts'
// plain structs. Secrets come from files only (token_file, password_file):
// an alert channel's credentials never sit in the config a grower pastes
// into a forum post.
#include <string>
#include <string_view>

#include "hydro/alerts/config.hpp"
#include "hydro/common/config_reader.hpp"

namespace hydro::alerts {

AlertsConfig parse_alerts_config(config::ObjectReader r, config::Issues& issues);

// Why `url` is not an acceptable URL with one of `schemes` ("http",
// "https"), or empty when it is.
std::string url_problem(std::string_view url, std::initializer_list<std::string_view> schemes);

}  // namespace hydro::alerts
