#pragma once
// `hydroctl config check FILE`: the whole file through hydrod's own composed
// parser (hydro_config), offline, as the daemon that reads it would run it.
// hydrod@NAME (`hydrod --instance NAME`) defaults mqtt.device_id to NAME, so
// the check takes the instance from, first to last:
//   -i NAME / --instance NAME on the command line,
//   the file name, when FILE is ctx.config_dir/NAME.json (/etc/hydroctl;
//   hydroctl.json is the plain hydrod.service's),
//   $HYDROCTL_INSTANCE.
#include <optional>
#include <string>

#include "commands.hpp"

namespace hydro::cli {

// The instance whose daemon would run on `file`; nullopt for the plain hydrod.
std::optional<std::string> config_check_instance(const std::string& file, const Context& ctx);

// Prints every warning and error (with its JSON path) or "FILE: ok" and, for
// an instance, the device id, state directory and socket it would use.
// kOk when hydrod would accept the file, kFailed otherwise.
// --json: the same as one JSON object on stdout (file, ok, instance, errors
// and warnings as {path, message}, as_instance), with the same exit code.
int check_config_file(const std::string& file, bool as_json, Context& ctx);

}  // namespace hydro::cli
