#include "hydro/app/instance.hpp"

#include <stdexcept>

#include "hydro/common/instance.hpp"

namespace hydro::app {

void apply_instance(const std::string& name, std::string& config_file, Overrides& overrides) {
  if (!instance::valid_name(name)) {
    throw std::invalid_argument(std::string("--instance: NAME must be ") + instance::kNameRule +
                                ", not '" + name + "'");
  }
  if (config_file.empty()) config_file = instance::config_file(name);
  if (!overrides.state_dir) overrides.state_dir = instance::state_dir(name);
  if (!overrides.socket_path) overrides.socket_path = instance::socket_path(name);
  overrides.instance = name;
}

}  // namespace hydro::app
