// The commands that need no daemon: config check, ports.
#include <iomanip>
#include <ostream>
#include <sstream>

#include "commands.hpp"
#include "config_check.hpp"
#include "hydro/link/serial_port.hpp"
#include "instance.hpp"

namespace hydro::cli {

using nlohmann::json;

int cmd_config(const Args& args, Context& ctx) {
  std::string action, file;
  bool as_json = false;
  auto cli =
      command_parser("config check FILE [--json]",
                     "Validates a whole hydrod config file without a daemon: every section, every\n"
                     "error with its JSON path. Exit 0 when hydrod would accept it, 1 otherwise.\n"
                     "As hydrod@NAME runs it (mqtt.device_id defaults to NAME) when -i NAME\n"
                     "says so, or FILE is /etc/hydroctl/NAME.json, or $HYDROCTL_INSTANCE is NAME.");
  cli.positional("ACTION", "check, the only one", action).required();
  cli.positional("FILE", "the config file", file).required();
  cli.flag("--json", "the result as JSON (each error with its path)", as_json);
  if (!parse_args(cli, args, ctx)) return kOk;
  if (action != "check")
    throw UsageError("unknown config command '" + action + "' (expected check)");
  return check_config_file(file, as_json, ctx);
}

namespace {

std::string hex4(std::optional<std::uint16_t> v) {
  if (!v) return "----";
  std::ostringstream o;
  o << std::hex << std::setw(4) << std::setfill('0') << *v;
  return o.str();
}

}  // namespace

int cmd_ports(const Args& args, Context& ctx) {
  bool as_json = false;
  auto cli = command_parser(
      "ports [--json]",
      "Lists the serial ports of this machine with USB vendor:product ids, serial\n"
      "numbers and /dev/serial/by-id names, to fill in the config's \"serial\" section,\n"
      "and which daemon's config names each: hydrod (/etc/hydroctl/hydroctl.json) or\n"
      "hydrod@NAME (/etc/hydroctl/NAME.json). Configs it cannot read (0640, group\n"
      "hydroctl) or whose port is absent are listed after the table.");
  cli.flag("--json", "the ports as JSON, each with used_by", as_json);
  if (!parse_args(cli, args, ctx)) return kOk;
  const auto ports = link::list_ports();
  const auto daemons = configured_daemons(ctx.config_dir);
  if (as_json) {
    json j = json::array();
    for (const auto& p : ports) {
      json port = p.to_json();
      port["used_by"] = users_of(p, daemons);
      j.push_back(std::move(port));
    }
    ctx.out << j.dump(2) << '\n';
    return kOk;
  }
  if (ports.empty()) {
    ctx.out << "no serial ports found (is the Mega plugged in? for mega-sim use its --pty path)\n";
    print_unmatched(ports, daemons, ctx.out);
    return kOk;
  }
  ctx.out << std::left << std::setw(16) << "PORT" << std::setw(11) << "VID:PID" << std::setw(22)
          << "SERIAL"
          << "DESCRIPTION\n";
  for (const auto& p : ports) {
    ctx.out << std::left << std::setw(16) << p.path << std::setw(11)
            << (hex4(p.usb_vid) + ":" + hex4(p.usb_pid)) << std::setw(22)
            << (p.serial.empty() ? "-" : p.serial) << p.description << '\n';
    if (!p.by_id.empty()) ctx.out << "  by-id: " << p.by_id << '\n';
    for (const auto& unit : users_of(p, daemons)) ctx.out << "  used by: " << unit << '\n';
  }
  print_unmatched(ports, daemons, ctx.out);
  return kOk;
}

}  // namespace hydro::cli
