#pragma once
// Internals of hydroctl shared by its command files.
#include <cstdint>
#include <optional>
#include <ostream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "hydro/cli/cli.hpp"
#include "hydro/common/options.hpp"
#include "hydro/protocol/codec.h"

namespace hydro::cli {

// The pumps are the firmware's channels (firmware-bridge/protocol/
// commands.def), in its order; `dosing` leaves out the water pump.
inline std::vector<std::string> pump_names(bool dosing_only = false) {
  std::vector<std::string> out;
  for (const auto c : protocol::kChannels)
    if (!dosing_only || protocol::is_dosing(c)) out.emplace_back(protocol::name(c));
  return out;
}
// "ph_up, ph_down, ab_mix or water"
inline std::string pump_list(bool dosing_only = false) {
  const auto names = pump_names(dosing_only);
  std::string text;
  for (std::size_t i = 0; i < names.size(); ++i)
    text += (i == 0 ? "" : i + 1 == names.size() ? " or " : ", ") + names[i];
  return text;
}

// A bad command line: exit 2 with the message and a pointer to --help.
using UsageError = options::UsageError;

// hydrod replied ok:false: exit 1 with its message and details.
class Refused : public std::runtime_error {
 public:
  Refused(const std::string& code, const std::string& message, std::vector<std::string> details)
      : std::runtime_error(message), code_(code), details_(std::move(details)) {}
  [[nodiscard]] const std::string& code() const { return code_; }
  [[nodiscard]] const std::vector<std::string>& details() const { return details_; }

 private:
  std::string code_;
  std::vector<std::string> details_;
};

// A command's arguments, after its name.
using Args = std::vector<std::string>;

// The parser of one command: "usage: hydroctl " + `usage` and its
// description. The caller adds the command's rows, then calls parse_args.
options::Parser command_parser(const std::string& usage, std::string description);
// Adds the global options (-i/--instance, --socket, --timeout) after the
// command's rows, so they may follow the command too, and parses `args`;
// false when --help was given and its text printed.
bool parse_args(options::Parser& cli, const Args& args, Context& ctx);
// The global options' rows: `brief` help in a command's --help, the whole
// story in hydroctl --help.
void add_global_options(options::Parser& cli, Context& ctx, bool brief);

double parse_number(const std::string& text, const std::string& what);
// A reply's number with `decimals` decimals, "-" when it is not a number.
std::string fixed_text(const nlohmann::json& v, int decimals);

// One request to hydrod; returns `result` or throws Refused / Unreachable /
// ProtocolError. `pass_fd` goes with the request (Client::request).
nlohmann::json call(Context& ctx, nlohmann::json request, int pass_fd = -1);
// --json: prints `result` as is and returns true; false (print nothing)
// without it.
bool print_json(const nlohmann::json& result, bool as_json, Context& ctx);

// Human times in the operator's local time zone.
std::string local_clock(std::int64_t wall_ms);     // "10:02:03"
std::string local_datetime(std::int64_t wall_ms);  // "2024-05-01 10:02:03"
// An ISO time from a reply shown as local_datetime(); the text itself when unparsable.
std::string show_time(const nlohmann::json& iso);
std::string seconds_text(double s);  // "42 s", "3 min 20 s", "2 h 5 min"

// obj[key], or null when `obj` is no object or has no such key.
const nlohmann::json& field(const nlohmann::json& obj, const char* key);

// The commands, one per file (cli.cpp's table lists them): each parses its
// own arguments and returns the exit code.
int cmd_status(const Args& args, Context& ctx);
int cmd_history(const Args& args, Context& ctx);
int cmd_dose(const Args& args, Context& ctx);
int cmd_pause(const Args& args, Context& ctx);
int cmd_resume(const Args& args, Context& ctx);
int cmd_alarms(const Args& args, Context& ctx);
int cmd_calibrate(const Args& args, Context& ctx);
int cmd_reload(const Args& args, Context& ctx);
int cmd_tune(const Args& args, Context& ctx);
int cmd_profile(const Args& args, Context& ctx);
int cmd_bottle(const Args& args, Context& ctx);
int cmd_config(const Args& args, Context& ctx);
int cmd_ports(const Args& args, Context& ctx);
int cmd_flash(const Args& args, Context& ctx);
int cmd_alerts(const Args& args, Context& ctx);
int cmd_backup(const Args& args, Context& ctx);
int cmd_restore(const Args& args, Context& ctx);
// The band with EC, the crop profile and probe health, for `status`.
void print_grower(const nlohmann::json& state, std::ostream& o);
// The learned response and the last shaped dose, for `status`.
void print_adaptive(const nlohmann::json& state, std::ostream& o);
// The bottles of a status (or a `bottle list` reply), bottle_cmd.cpp.
void print_bottles(const nlohmann::json& state, std::ostream& o);

}  // namespace hydro::cli
