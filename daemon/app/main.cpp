// hydrod: the hydroctl controller daemon. A thin main over hydro_app.
#include <csignal>
#include <filesystem>
#include <cstdio>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include <utility>  // Boost 1.74 Asio in C++20 needs it first
#include <boost/asio/io_context.hpp>
#include <boost/asio/signal_set.hpp>
#include <spdlog/spdlog.h>

#include "hydro/app/daemon.hpp"
#include "hydro/app/instance.hpp"
#include "hydro/app/service.hpp"
#include "hydro/common/options.hpp"
#include "hydro/common/version.hpp"
#include "hydro/config/history.hpp"

namespace {

// sysexits.h EX_CONFIG: systemd's RestartPreventExitStatus stops a restart
// loop over a config that cannot get better by itself.
constexpr int kExitConfig = 78;
constexpr int kExitUsage = 2;

// hydrod's options; an exit status when it should not start (--help, or a
// bad command line, which is named).
std::optional<int> parse_command_line(int argc, char** argv, std::string& config_file,
                                      hydro::app::Overrides& overrides) {
  hydro::options::Parser cli(
      "hydrod --config FILE | --instance NAME [--state-dir DIR] [--socket PATH] [--port PATH]",
      "\nThe hydroctl controller daemon: doses pH Up, pH Down and AB mix by the fuzzy\n"
      "controller and keeps the reservoir level, through the hydro-bridge firmware.");
  std::optional<std::string> instance;
  cli.value("--config", "FILE", "the JSON config (docs/configuration.md)", config_file);
  cli.value("--instance", "NAME",
            "be hydrod@NAME, one of several (one per reservoir): defaults --config\n"
            "/etc/hydroctl/NAME.json, --state-dir /var/lib/hydroctl/NAME, --socket\n"
            "/run/hydroctl/NAME/hydrod.sock and mqtt.device_id NAME",
            instance);
  cli.value("--state-dir", "DIR", "overrides state_dir (history database, telemetry buffer)",
            overrides.state_dir);
  cli.value("--socket", "PATH", "overrides socket.path (the control socket)", overrides.socket_path);
  cli.value("--port", "PATH", "overrides serial.port (the Mega's serial device or pty)",
            overrides.port);
  bool version = false;
  cli.version(version);
  cli.epilog(
      "Signals: SIGHUP reloads the config (an invalid file is rejected and the\n"
      "running one kept); SIGTERM/SIGINT stop the pumps and exit.");
  try {
    if (!cli.parse(std::vector<std::string>(argv + 1, argv + argc))) {
      std::cout << cli.help();
      return 0;
    }
    if (version) return hydro::version::print("hydrod");
    if (instance) hydro::app::apply_instance(*instance, config_file, overrides);
    if (config_file.empty()) throw hydro::options::UsageError("--config FILE or --instance NAME is required");
  } catch (const std::invalid_argument& e) {  // options::UsageError, a bad instance name
    std::cerr << "hydrod: " << e.what() << "\n" << cli.help();
    return kExitUsage;
  }
  return std::nullopt;
}

}  // namespace

int main(int argc, char** argv) {
  if (hydro::version::requested(argc, argv)) return hydro::version::print("hydrod");
  std::string config_file;
  hydro::app::Overrides overrides;
  if (const auto exit = parse_command_line(argc, argv, config_file, overrides)) return *exit;

  // Relative paths from the shell mean "from here"; the daemon must not
  // depend on its working directory afterwards.
  for (auto* o : {&overrides.state_dir, &overrides.socket_path, &overrides.port})
    if (*o) **o = std::filesystem::absolute(**o).lexically_normal().string();

  hydro::config::Issues issues;
  auto config = hydro::app::load_config(config_file, overrides, issues);
  for (const auto& w : issues.warnings()) std::cerr << "hydrod: warning: " << w.str() << "\n";
  if (!config) {
    for (const auto& e : issues.errors()) std::cerr << "hydrod: " << config_file << ": " << e.str() << "\n";
    return kExitConfig;
  }
  hydro::app::setup_logging(config->app.log);
  std::signal(SIGPIPE, SIG_IGN);
  // Before anything talks to the Mega (opening the port resets it) or says ready.
  if (const auto err = hydro::app::state_dir_problem(
          config->app.state_dir,
          hydro::history::history_db_path(config->history, config->app.state_dir))) {
    spdlog::critical("cannot start: {}", *err);
    return 1;
  }

  boost::asio::io_context io(1);
  hydro::app::SystemdNotifier notifier(io);
  hydro::app::Daemon daemon(io, config_file, overrides, std::move(*config));
  try {
    daemon.start();
  } catch (const std::exception& e) {
    spdlog::critical("cannot start: {}", e.what());
    return 1;
  }

  boost::asio::signal_set signals(io, SIGINT, SIGTERM, SIGHUP);
  std::function<void()> wait_signal = [&] {
    signals.async_wait([&](const boost::system::error_code& ec, int sig) {
      if (ec) return;
      if (sig == SIGHUP) {
        spdlog::info("SIGHUP: reloading {}", config_file);
        notifier.reloading();
        daemon.reload();
        notifier.ready();
      } else {
        spdlog::info("{}: stopping", sig == SIGTERM ? "SIGTERM" : "SIGINT");
        notifier.stopping();
        daemon.shutdown([&] {
          signals.cancel();
          io.stop();
        });
      }
      wait_signal();
    });
  };
  wait_signal();

  daemon.on_status_change([&](const std::string& line) { notifier.status(line); });
  notifier.status(daemon.status_line());
  notifier.ready();
  notifier.start_watchdog();
  spdlog::info("hydrod ready");
  io.run();
  spdlog::info("hydrod stopped");
  return 0;
}
