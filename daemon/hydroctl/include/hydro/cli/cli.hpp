#pragma once
// `hydroctl`: the grower's command line. Everything but main() lives here so
// tests can run commands against a real socket and read what they print.
#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <iosfwd>
#include <string>
#include <vector>

#include "hydro/common/instance.hpp"
#include "hydro/common/options.hpp"

namespace hydro::cli {

enum Exit : int {
  kOk = 0,
  kFailed = 1,       // the daemon refused, or the command failed
  kUsage = 2,        // bad command line
  kUnreachable = 3,  // no daemon at the socket
};

inline constexpr const char* kDefaultSocket = "/run/hydroctl/hydrod.sock";

struct Context {
  Context(std::istream& i, std::ostream& o, std::ostream& e) : in(i), out(o), err(e) {}
  std::istream& in;
  std::ostream& out;
  std::ostream& err;
  std::string socket_path = kDefaultSocket;  // main(): $HYDROCTL_SOCKET if set
  // One hydrod per reservoir (hydrod@NAME): main() puts $HYDROCTL_INSTANCE
  // here; -i NAME talks to NAME's socket under runtime_dir; `ports` reads the
  // configs in config_dir. Tests point both at scratch directories.
  std::string instance;
  bool instance_on_command_line = false;  // -i NAME set `instance`, not the environment
  std::string runtime_dir{hydro::instance::kRuntimeDir};
  std::string config_dir{hydro::instance::kConfigDir};
  std::chrono::milliseconds timeout{10'000};
  bool out_is_tty = false;  // --watch redraws in place only on a terminal
  std::function<std::int64_t()> now_ms;            // wall clock, unix ms
  std::function<void(std::chrono::milliseconds)> sleep;  // between --watch refreshes
  // Set by `hydroctl __complete`: a command's parse_args stores its parser's
  // options here and returns false, so the command does nothing.
  std::vector<options::Parser::Option>* collect_options = nullptr;
};

// args exclude the program name. Returns the exit code.
int run(const std::vector<std::string>& args, Context& ctx);

// Command-line times for --since/--until: "90s", "30m", "2h", "3d", "1w"
// (that long before now), "now", "@UNIX_SECONDS", or ISO-8601
// "2024-05-01", "2024-05-01T10:00[:00]" (local time) with an optional "Z" or
// "+02:00". nullopt when it is none of these; then `why`, if given, says
// what was wrong when it is more than "not a time" (a date that does not
// exist, an offset beyond +-18:00).
std::optional<std::int64_t> parse_time_arg(const std::string& text, std::int64_t now_ms,
                                           std::string* why = nullptr);

}  // namespace hydro::cli
