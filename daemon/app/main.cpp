// hydrod: the hydroctl controller daemon. A thin main over hydro_app.
#include <csignal>
#include <filesystem>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include <utility>  // Boost 1.74 Asio in C++20 needs it first
#include <boost/asio/io_context.hpp>
#include <boost/asio/signal_set.hpp>
#include <spdlog/spdlog.h>

#include "hydro/app/daemon.hpp"
#include "hydro/app/service.hpp"
#include "hydro/common/version.hpp"

namespace {

// sysexits.h EX_CONFIG: systemd's RestartPreventExitStatus stops a restart
// loop over a config that cannot get better by itself.
constexpr int kExitConfig = 78;
constexpr int kExitUsage = 2;

void usage(std::ostream& out) {
  out << "usage: hydrod --config FILE [--state-dir DIR] [--socket PATH] [--port PATH]\n"
         "\n"
         "The hydroctl controller daemon: doses pH Up, pH Down and AB mix by the fuzzy\n"
         "controller and keeps the reservoir level, through the hydro-bridge firmware.\n"
         "\n"
         "  --config FILE     the JSON config (docs/configuration.md)\n"
         "  --state-dir DIR   overrides state_dir (history database, telemetry buffer)\n"
         "  --socket PATH     overrides socket.path (the control socket)\n"
         "  --port PATH       overrides serial.port (the Mega's serial device or pty)\n"
         "  --help            this text\n"
         "\n"
         "Signals: SIGHUP reloads the config (an invalid file is rejected and the\n"
         "running one kept); SIGTERM/SIGINT stop the pumps and exit.\n";
}

}  // namespace

int main(int argc, char** argv) {
  if (hydro::version::requested(argc, argv)) return hydro::version::print("hydrod");
  std::string config_file;
  hydro::app::Overrides overrides;
  const std::vector<std::string> args(argv + 1, argv + argc);
  for (std::size_t i = 0; i < args.size(); ++i) {
    const auto& a = args[i];
    auto value = [&](const char* name) -> const std::string* {
      if (i + 1 >= args.size()) {
        std::cerr << "hydrod: " << name << " needs a value\n";
        return nullptr;
      }
      return &args[++i];
    };
    if (a == "--help" || a == "-h") {
      usage(std::cout);
      return 0;
    }
    const std::string* v = nullptr;
    if (a == "--config" && (v = value("--config"))) {
      config_file = *v;
    } else if (a == "--state-dir" && (v = value("--state-dir"))) {
      overrides.state_dir = *v;
    } else if (a == "--socket" && (v = value("--socket"))) {
      overrides.socket_path = *v;
    } else if (a == "--port" && (v = value("--port"))) {
      overrides.port = *v;
    } else {
      if (v == nullptr && (a == "--config" || a == "--state-dir" || a == "--socket" ||
                           a == "--port"))
        return kExitUsage;
      std::cerr << "hydrod: unknown argument '" << a << "'\n";
      usage(std::cerr);
      return kExitUsage;
    }
  }
  if (config_file.empty()) {
    std::cerr << "hydrod: --config FILE is required\n";
    usage(std::cerr);
    return kExitUsage;
  }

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
