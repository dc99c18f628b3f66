// hydroctl's entry: the global options, the table of commands, and turning
// what a command throws into its exit code. The commands live in their own
// files (commands.hpp lists them).
#include "hydro/cli/cli.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>

#include "commands.hpp"
#include "hydro/cli/client.hpp"
#include "hydro/cli/fis_cmd.hpp"
#include "hydro/common/crops.hpp"
#include "hydro/common/version.hpp"
#include "instance.hpp"

namespace hydro::cli {

namespace {

int cmd_fis(const Args& args, Context& ctx) {
  return fis::cli_main(args, ctx.in, ctx.out, ctx.err);
}

// Shell completion of a command's positional words: the candidates for the
// one at `index` (0: the first after the command's name), given the
// positionals before it.
using Words = std::vector<std::string>;
using PositionalWords = Words (*)(std::size_t index, const Words& before);

Words no_words(std::size_t, const Words&) { return {}; }
Words dose_words(std::size_t i, const Words&) { return i == 0 ? pump_names() : Words{}; }
Words alarms_words(std::size_t i, const Words&) { return i == 0 ? Words{"ack"} : Words{}; }
Words alerts_words(std::size_t i, const Words&) { return i == 0 ? Words{"test"} : Words{}; }
Words bottle_words(std::size_t i, const Words& before) {
  if (i == 0) return {"list", "set", "refill"};
  return i == 1 && before[0] != "list" ? pump_names(true) : Words{};
}
Words calibrate_words(std::size_t i, const Words&) { return i == 0 ? Words{"ph", "tds"} : Words{}; }
Words config_words(std::size_t i, const Words&) { return i == 0 ? Words{"check"} : Words{}; }
Words fis_words(std::size_t i, const Words&) { return i == 0 ? fis::subcommands() : Words{}; }
Words tune_words(std::size_t i, const Words&) {
  if (i == 0) return {"reset"};
  return i == 1 ? pump_names(true) : Words{};
}
Words profile_words(std::size_t i, const Words& before) {
  if (i == 0) return {"list", "show", "set", "clear"};
  if (i != 1 || (before[0] != "show" && before[0] != "set")) return {};
  return {crops::kCropNames.begin(), crops::kCropNames.end()};
}

// The commands: the main --help lists them in this order.
struct Command {
  const char* name;
  const char* synopsis;  // after the name
  const char* summary;   // '\n' continues it on the next line
  int (*run)(const Args&, Context&);
  PositionalWords words;
};
constexpr Command kCommands[] = {
    {"status", "[--json] [--watch [S]]", "readings, pumps, cycle, today's doses, alarms, link",
     cmd_status, no_words},
    {"history", "[--since T] [--csv|--svg FILE|--json] [--db FILE]",
     "what happened (readings, doses, ...); --db reads a\ncopied database offline", cmd_history, no_words},
    {"dose", "PUMP AMOUNT", "manual dose, e.g. 'dose ph_up 500ms', 'dose ab_mix 5ml'", cmd_dose, dose_words},
    {"pause", "", "stop automatic dosing and filling", cmd_pause, no_words},
    {"resume", "", "restart them", cmd_resume, no_words},
    {"alarms", "[ack ID]", "list alarms, acknowledge one", cmd_alarms, alarms_words},
    {"alerts", "[test [CHANNEL]]", "alert channels, sent and queued alerts; send a test",
     cmd_alerts, alerts_words},
    {"calibrate", "ph|tds [--point V | --save | --clear]", "probe calibration", cmd_calibrate, calibrate_words},
    {"reload", "", "re-read hydrod's config file (like SIGHUP)", cmd_reload, no_words},
    {"tune", "reset [PUMP] [--refill|--bottle]", "forget the learned reservoir response", cmd_tune, tune_words},
    {"profile", "list|show NAME|set NAME [--stage S]|clear", "crop profiles and the band",
     cmd_profile, profile_words},
    {"bottle", "[list]|set PUMP ML|refill PUMP", "the dosing bottles: mL left, days left, use per day",
     cmd_bottle, bottle_words},
    {"backup", "FILE|DIR [--keep N]",
     "a consistent snapshot of the running hydrod: history,\nstate, config, outboxes (one archive)",
     cmd_backup, no_words},
    {"restore", "FILE [-i NAME | --state-dir DIR]",
     "put a backup back, hydrod stopped (checked first;\noffline)", cmd_restore, no_words},
    {"config", "check FILE", "validate a hydrod config file (offline)", cmd_config, config_words},
    {"ports", "[--json]",
     "serial ports, their USB ids and which hydrod uses\neach (from the configs in /etc/hydroctl; "
     "offline)",
     cmd_ports, no_words},
    {"flash", "[--port P] [--active-low] [--dry-run]", "write the firmware to the Mega", cmd_flash, no_words},
    {"fis", "eval|surface|terms|check|tune",
     "evaluate, plot and tune the fuzzy controller (offline)", cmd_fis, fis_words},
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

// `hydroctl __complete WORD...`: the candidates for the word after WORDs, one
// per line (daemon/hydroctl/completion/hydroctl.bash filters them by what is
// typed). Made from the tables above and each command's own parser, so the
// completion cannot drift from the commands.
int complete(const Words& words, Context& ctx) {
  // Nothing here may reach a daemon, whatever a command does with no args.
  ctx.socket_path = "/nonexistent/hydroctl-completion";
  std::vector<options::Parser::Option> global;
  {
    options::Parser p("");
    add_global_options(p, ctx, true);
    global = p.options();
  }
  const auto takes_value = [](const std::vector<options::Parser::Option>& opts, const std::string& w) {
    return std::any_of(opts.begin(), opts.end(),
                       [&](const auto& o) { return o.name == w && o.takes_value; });
  };
  const auto print_options = [&](const std::vector<options::Parser::Option>& opts) {
    for (const auto& o : opts) ctx.out << o.name << "\n";
  };
  std::size_t i = 0;
  for (; i < words.size() && words[i].starts_with('-'); ++i)
    if (takes_value(global, words[i])) ++i;
  if (i > words.size()) {  // the word is a global option's value
    // -i NAME: hydrod@NAME's config is config_dir/NAME.json.
    const auto& option = words.back();
    std::error_code ec;
    if (option == "-i" || option == "--instance")
      for (const auto& e : std::filesystem::directory_iterator(ctx.config_dir, ec))
        if (e.path().extension() == ".json" && e.path().stem() != "hydroctl" &&
            instance::valid_name(e.path().stem().string()))
          ctx.out << e.path().stem().string() << "\n";
    return kOk;
  }
  if (i == words.size()) {
    print_options(global);
    ctx.out << "--version\n-V\nhelp\n";
    for (const Command& c : kCommands) ctx.out << c.name << "\n";
    return kOk;
  }
  const Command* command = find_command(words[i]);
  if (command == nullptr) return kOk;
  const Words rest(words.begin() + static_cast<std::ptrdiff_t>(i) + 1, words.end());

  std::vector<options::Parser::Option> opts;
  if (command->run == cmd_fis) {
    // fis has a parser per subcommand: its options follow the subcommand.
    const auto sub = std::find_if(rest.begin(), rest.end(), [](const auto& w) { return !w.starts_with('-'); });
    opts = sub == rest.end() ? std::vector<options::Parser::Option>{{"--help", false}}
                             : fis::subcommand_options(*sub);
  } else {
    ctx.collect_options = &opts;
    command->run({}, ctx);
    ctx.collect_options = nullptr;
  }
  // A value option's value (a file, a number) is not ours to complete, nor
  // counted as a positional.
  if (!rest.empty() && takes_value(opts, rest.back())) return kOk;
  Words positionals;
  for (std::size_t k = 0; k < rest.size(); ++k) {
    if (takes_value(opts, rest[k])) ++k;
    else if (!rest[k].starts_with('-')) positionals.push_back(rest[k]);
  }
  print_options(opts);
  for (const auto& w : command->words(positionals.size(), positionals)) ctx.out << w << "\n";
  return kOk;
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
  if (ctx.collect_options != nullptr) {
    *ctx.collect_options = cli.options();
    return false;
  }
  if (cli.parse(args)) return true;
  ctx.out << cli.help();
  return false;
}

int run(const std::vector<std::string>& argv, Context& ctx) {
  std::string cmd;
  Args args;
  try {
    if (!argv.empty() && argv[0] == "__complete") return complete({argv.begin() + 1, argv.end()}, ctx);
    use_instance_from_environment(ctx);
    options::Parser cli("hydroctl [-i NAME | --socket PATH] [--timeout S] <command> [options]",
                        "Talk to hydrod, the hydroponic rack controller, over its control socket.");
    add_global_options(cli, ctx, false);
    bool version = false;
    cli.version(version);
    cli.positional("COMMAND", "one of the commands below", cmd);
    cli.rest("ARGS", "its arguments and options",
             [&args](const std::string& a) { args.push_back(a); });
    cli.options_first().epilog(main_epilog());
    const bool parsed = cli.parse(argv);
    if (parsed && version) {
      ctx.out << "hydroctl " << version::text() << "\n";
      return kOk;
    }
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
