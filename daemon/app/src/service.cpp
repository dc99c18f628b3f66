#include "hydro/app/service.hpp"

#include <systemd/sd-daemon.h>

#include <spdlog/sinks/base_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/sinks/systemd_sink.h>
#include <spdlog/spdlog.h>

#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <mutex>

namespace hydro::app {

bool journal_stream_is(const char* journal_stream, int fd) {
  if (journal_stream == nullptr) return false;
  unsigned long long dev = 0, ino = 0;
  char end = 0;
  if (std::sscanf(journal_stream, "%llu:%llu%c", &dev, &ino, &end) != 2) return false;
  struct stat st {};
  return ::fstat(fd, &st) == 0 && st.st_dev == dev && st.st_ino == ino;
}

int syslog_priority(spdlog::level::level_enum level) {
  switch (level) {
    case spdlog::level::critical: return 2;
    case spdlog::level::err: return 3;
    case spdlog::level::warn: return 4;
    case spdlog::level::info: return 6;
    default: return 7;  // debug, trace
  }
}

namespace {

// stderr as a journal stream reads a leading "<N>" as the line's syslog
// priority (sd-daemon(3)), so `journalctl -p warning` finds hydrod's
// warnings; the journal stamps the time itself.
class PrioritySink final : public spdlog::sinks::base_sink<std::mutex> {
 protected:
  void sink_it_(const spdlog::details::log_msg& msg) override {
    spdlog::memory_buf_t text;
    formatter_->format(msg, text);
    std::fprintf(stderr, "<%d>%.*s", syslog_priority(msg.level), static_cast<int>(text.size()),
                 text.data());
  }
  void flush_() override { std::fflush(stderr); }
};

}  // namespace

void setup_logging(const LogConfig& config) {
  std::shared_ptr<spdlog::logger> logger;
  if (config.target == LogTarget::console && journal_stream_is(std::getenv("JOURNAL_STREAM"), 2)) {
    logger = std::make_shared<spdlog::logger>("hydrod", std::make_shared<PrioritySink>());
    logger->set_pattern("%v");
  } else if (config.target == LogTarget::journal) {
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
void SystemdNotifier::reloading() {
  // MONOTONIC_USEC lets Type=notify-reload (systemd 253) tell this reload from
  // an earlier one.
  timespec now{};
  ::clock_gettime(CLOCK_MONOTONIC, &now);
  const auto usec = static_cast<unsigned long long>(now.tv_sec) * 1'000'000ULL +
                    static_cast<unsigned long long>(now.tv_nsec) / 1000ULL;
  sd_notifyf(0, "RELOADING=1\nMONOTONIC_USEC=%llu", usec);
}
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

namespace {

// Creates and removes a file in `dir`: what SQLite's journal and WAL need.
std::optional<std::string> cannot_create_in(const std::string& what, const std::string& dir) {
  std::string probe = dir + "/.hydrod-write-check-XXXXXX";
  const int fd = ::mkstemp(probe.data());
  if (fd < 0)
    return what + " " + dir + " is not writable (" + std::strerror(errno) +
           "): hydrod keeps its history and state there";
  ::close(fd);
  ::unlink(probe.c_str());
  return std::nullopt;
}

}  // namespace

std::optional<std::string> state_dir_problem(const std::string& state_dir,
                                             const std::string& db_file) {
  std::error_code ec;
  std::filesystem::create_directories(state_dir, ec);
  if (ec) return "state_dir " + state_dir + ": " + ec.message();
  if (auto err = cannot_create_in("state_dir", state_dir)) return err;
  const auto db_dir = std::filesystem::path(db_file).parent_path().string();
  if (!db_dir.empty() && db_dir != state_dir)
    if (auto err = cannot_create_in("the history database's directory", db_dir)) return err;
  if (::access(db_file.c_str(), F_OK) == 0 && ::access(db_file.c_str(), W_OK) != 0)
    return "history database " + db_file + " is not writable (" + std::strerror(errno) + ")";
  return std::nullopt;
}

}  // namespace hydro::app
