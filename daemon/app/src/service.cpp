#include "hydro/app/service.hpp"

#include <systemd/sd-daemon.h>

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/sinks/systemd_sink.h>
#include <spdlog/spdlog.h>

#include <memory>

namespace hydro::app {

void setup_logging(const LogConfig& config) {
  std::shared_ptr<spdlog::logger> logger;
  if (config.target == LogTarget::journal) {
    // The journal stamps time, unit and priority itself.
    logger = std::make_shared<spdlog::logger>(
        "hydrod", std::make_shared<spdlog::sinks::systemd_sink_mt>("hydrod"));
    logger->set_pattern("%v");
  } else {
    logger = std::make_shared<spdlog::logger>(
        "hydrod", std::make_shared<spdlog::sinks::stderr_color_sink_mt>());
    logger->set_pattern("%Y-%m-%d %H:%M:%S.%e %^%-5l%$ %v");
  }
  logger->set_level(spdlog::level::from_str(config.level));
  logger->flush_on(spdlog::level::warn);
  spdlog::set_default_logger(std::move(logger));
}

void SystemdNotifier::ready() { sd_notify(0, "READY=1"); }
void SystemdNotifier::status(const std::string& text) {
  sd_notify(0, ("STATUS=" + text).c_str());
}
void SystemdNotifier::reloading() { sd_notify(0, "RELOADING=1"); }
void SystemdNotifier::stopping() { sd_notify(0, "STOPPING=1"); }

void SystemdNotifier::start_watchdog() {
  std::uint64_t usec = 0;
  if (sd_watchdog_enabled(0, &usec) <= 0 || usec == 0) return;
  interval_ = std::chrono::microseconds(usec / 2);
  spdlog::info("systemd watchdog: pinging every {} ms", interval_.count() / 1000);
  arm();
}

void SystemdNotifier::arm() {
  sd_notify(0, "WATCHDOG=1");
  watchdog_.expires_after(interval_);
  watchdog_.async_wait([this](const boost::system::error_code& ec) {
    if (!ec) arm();
  });
}

}  // namespace hydro::app
