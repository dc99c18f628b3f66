#pragma once
// `hydrod --instance NAME`, as hydrod@NAME.service runs it: one hydrod per
// reservoir. NAME gives the defaults the command line does not
// (hydro/common/instance.hpp): the config /etc/hydroctl/NAME.json, the state
// in /var/lib/hydroctl/NAME, the socket /run/hydroctl/NAME/hydrod.sock, and,
// unless the config sets one, mqtt.device_id NAME, so two instances on one
// broker have their own client id and topics and do not take each other's
// session.
#include <optional>
#include <string>

#include "hydro/config/instance.hpp"  // parse_instance_config_file
#include "hydro/app/reload.hpp"

namespace hydro::app {

// Fills config_file and the overrides from NAME where they are not set yet;
// throws std::invalid_argument naming the rule when NAME breaks it.
void apply_instance(const std::string& name, std::string& config_file, Overrides& overrides);

}  // namespace hydro::app
