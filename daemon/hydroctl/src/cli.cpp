// hydroctl's entry: the global options, the table of commands, and turning
// what a command throws into its exit code. The commands live in their own
// files (commands.hpp lists them).
#include "hydro/cli/cli.hpp"

#include <algorithm>
#include <cmath>
#include <iostream>

#include "commands.hpp"
#include "hydro/cli/client.hpp"
#include "hydro/cli/fis_cmd.hpp"
#include "instance.hpp"

namespace hydro::cli {

namespace {

int cmd_fis(const Args& args, Context& ctx) {
  return fis::cli_main(args, ctx.in, ctx.out, ctx.err);
}

// The commands: the main --help lists them in this order.
struct Command {
  const char* name;
  const char* synopsis;  // after the name
  const char* summary;   // '\n' continues it on the next line
  int (*run)(const Args&, Context&);
};
constexpr Command kCommands[] = {
    {"status", "[--json] [--watch [S]]", "readings, pumps, cycle, today's doses, alarms, link",
     cmd_status},
    {"history", "[--since T] [--csv|--svg FILE|--json] [--db FILE]",
     "what happened (readings, doses, ...); --db reads a\ncopied database offline", cmd_history},
    {"dose", "PUMP AMOUNT", "manual dose, e.g. 'dose ph_up 500ms', 'dose ab_mix 5ml'", cmd_dose},
    {"pause", "", "stop automatic dosing and filling", cmd_pause},
    {"resume", "", "restart them", cmd_resume},
    {"alarms", "[ack ID]", "list alarms, acknowledge one", cmd_alarms},
    {"calibrate", "ph|tds [--point V | --save | --clear]", "probe calibration", cmd_calibrate},
    {"reload", "", "re-read hydrod's config file (like SIGHUP)", cmd_reload},
    {"tune", "reset [PUMP] [--refill|--bottle]", "forget the learned reservoir response", cmd_tune},
    {"profile", "list|show NAME|set NAME [--stage S]|clear", "crop profiles and the band",
     cmd_profile},
    {"bottle", "[list]|set PUMP ML|refill PUMP", "the dosing bottles: mL left, days left, use per day",
     cmd_bottle},
    {"config", "check FILE", "validate a hydrod config file (offline)", cmd_config},
    {"ports", "[--json]",
     "serial ports, their USB ids and which hydrod uses\neach (from the configs in /etc/hydroctl; "
     "offline)",
     cmd_ports},
    {"flash", "[--port P] [--active-low] [--dry-run]", "write the firmware to the Mega", cmd_flash},
    {"fis", "eval|surface|terms|check|tune",
     "evaluate, plot and tune the fuzzy controller (offline)", cmd_fis},
};

const Command* find_command(const std::string& name) {
  const auto it = std::find_if(std::begin(kCommands), std::end(kCommands),
                               [&](const Command& c) { return name == c.name; });
  return it == std::end(kCommands) ? nullptr : it;
}

// The command list and exit codes, after the global options in --help.
std::string main_epilog() {
  constexpr std::size_t kColumn = 34;
  std::string out = "commands:\n";
  for (const Command& c : kCommands)
    out += options::help_row("  " + std::string(c.name) + (*c.synopsis ? " " : "") + c.synopsis,
                             c.summary, kColumn);
  return out +
         "\n"
         "exit codes:\n"
         "  0  ok\n"
         "  1  hydrod refused the request, or the command failed\n"
         "  2  usage error (bad command line)\n"
         "  3  hydrod unreachable (not running, wrong socket, no permission)\n"
         "\n"
         "Run 'hydroctl <command> --help' for the options of a command.";
}

}  // namespace

void add_global_options(options::Parser& cli, Context& ctx, bool brief) {
  cli.value("--instance", "NAME",
            brief ? "talk to hydrod@NAME"
                  : "talk to hydrod@NAME (one hydrod per reservoir): its socket\n"
                    "/run/hydroctl/NAME/hydrod.sock (default $HYDROCTL_INSTANCE,\n"
                    "which beats $HYDROCTL_SOCKET)",
            [&ctx](const std::string& name) { use_instance(name, "--instance", ctx); })
      .alias("-i");
  cli.value("--socket", "PATH",
            brief ? "hydrod's control socket"
                  : "hydrod's control socket (default $HYDROCTL_SOCKET, else\n" +
                        std::string(kDefaultSocket) + ")",
            [&ctx](const std::string& path) {
              if (path.empty()) throw UsageError("--socket needs a path");
              ctx.socket_path = path;
            });
  cli.value("--timeout", "S", "seconds to wait for a reply (default 10)",
            [&ctx](const std::string& text) {
              const double secs = parse_number(text, "--timeout");
              if (!(secs > 0 && secs <= 3600))
                throw UsageError("--timeout must be in (0, 3600] seconds");
              ctx.timeout = std::chrono::milliseconds(std::llround(secs * 1000));
            });
}

options::Parser command_parser(const std::string& usage, std::string description) {
  return options::Parser("hydroctl " + usage, std::move(description));
}

bool parse_args(options::Parser& cli, const Args& args, Context& ctx) {
  add_global_options(cli, ctx, true);
  if (cli.parse(args)) return true;
  ctx.out << cli.help();
  return false;
}

int run(const std::vector<std::string>& argv, Context& ctx) {
  std::string cmd;
  Args args;
  try {
    use_instance_from_environment(ctx);
    options::Parser cli("hydroctl [-i NAME | --socket PATH] [--timeout S] <command> [options]",
                        "Talk to hydrod, the hydroponic rack controller, over its control socket.");
    add_global_options(cli, ctx, false);
    cli.positional("COMMAND", "one of the commands below", cmd);
    cli.rest("ARGS", "its arguments and options",
             [&args](const std::string& a) { args.push_back(a); });
    cli.options_first().epilog(main_epilog());
    const bool parsed = cli.parse(argv);
    if (!parsed || cmd == "help") {
      // `hydroctl help dose` is `hydroctl dose --help`.
      if (parsed && !args.empty()) return run({args[0], "--help"}, ctx);
      ctx.out << cli.help();
      return kOk;
    }
    if (cmd.empty()) {
      ctx.err << cli.help();
      return kUsage;
    }
    const Command* command = find_command(cmd);
    if (command == nullptr) throw UsageError("unknown command '" + cmd + "'");
    return command->run(args, ctx);
  } catch (const UsageError& e) {
    const bool known = find_command(cmd) != nullptr;
    ctx.err << "hydroctl: " << (known ? cmd + ": " : "") << e.what() << "\nRun 'hydroctl "
            << (known ? cmd + " " : "") << "--help' for usage.\n";
    return kUsage;
  } catch (const Unreachable& e) {
    ctx.err << "hydroctl: " << e.what() << '\n';
    return kUnreachable;
  } catch (const Refused& e) {
    ctx.err << "hydroctl: " << cmd << ": hydrod " << (e.code() == "refused" ? "refused" : e.code())
            << ": " << e.what() << '\n';
    for (const auto& d : e.details()) ctx.err << "  " << d << '\n';
    return kFailed;
  } catch (const std::exception& e) {
    ctx.err << "hydroctl: " << (cmd.empty() ? "" : cmd + ": ") << e.what() << '\n';
    return kFailed;
  }
}

}  // namespace hydro::cli
