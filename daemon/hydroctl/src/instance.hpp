#pragma once
// hydroctl and one hydrod per reservoir (hydrod@NAME.service,
// docs/packaging.md): `-i NAME` / $HYDROCTL_INSTANCE pick that instance's
// socket, and `ports` says which daemon's config names which port.
#include <string>
#include <vector>

#include "commands.hpp"
#include "hydro/config/serial.hpp"
#include "hydro/link/serial_port.hpp"

namespace hydro::cli {

// -i NAME / --instance NAME (`from` names which, for the error): talk to
// hydrod@NAME. A bad NAME is a UsageError.
void use_instance(const std::string& name, const char* from, Context& ctx);
// $HYDROCTL_INSTANCE (ctx.instance, set by main) beats $HYDROCTL_SOCKET; the
// command line (--socket, -i), read after this, beats both.
void use_instance_from_environment(Context& ctx);

// A hydrod config found in ctx.config_dir: hydroctl.json is hydrod.service's,
// NAME.json is hydrod@NAME's.
struct ConfiguredDaemon {
  std::string unit;                  // "hydrod" or "hydrod@NAME"
  std::string file;
  link::PortSelector port;           // meaningful when problem is empty
  std::string problem;               // why its port is unknown (unreadable, invalid)
};
std::vector<ConfiguredDaemon> configured_daemons(const std::string& dir);
// Every hydrod on this machine, plain and per reservoir: those with a config
// in ctx.config_dir and those with a socket under ctx.runtime_dir, by unit
// name ("hydrod", "hydrod@NAME"), each with its socket.
struct KnownDaemon {
  std::string unit;
  std::string socket;
};
std::vector<KnownDaemon> known_daemons(const Context& ctx);
// The units whose config selects port `p`.
std::vector<std::string> users_of(const link::PortInfo& p, const std::vector<ConfiguredDaemon>& daemons);
// After the ports table: which configs name a port that is not there, and
// which could not be read (without the group hydroctl, 0640 configs cannot).
void print_unmatched(const std::vector<link::PortInfo>& ports,
                     const std::vector<ConfiguredDaemon>& daemons, std::ostream& o);

}  // namespace hydro::cli
