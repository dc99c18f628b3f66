#pragma once
// The service edge: logging to the console or the journal, and systemd's
// notify protocol (READY, STATUS, WATCHDOG, RELOADING, STOPPING). Outside
// systemd the notifications are no-ops.
#include <utility>  // Boost 1.74 Asio in C++20 needs it first

#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <spdlog/common.h>

#include <optional>
#include <string>

#include "hydro/config/hydrod.hpp"

namespace hydro::app {

// Console logging goes to stderr with a time stamp, unless stderr is the
// journal's stream (systemd sets JOURNAL_STREAM to its device:inode): then
// each line carries its "<N>" syslog priority instead.
void setup_logging(const LogConfig& config);
// Whether `journal_stream` ("DEV:INODE", as JOURNAL_STREAM) names file `fd`.
[[nodiscard]] bool journal_stream_is(const char* journal_stream, int fd);
[[nodiscard]] int syslog_priority(spdlog::level::level_enum level);

// Why hydrod cannot keep its state in `state_dir` (with the history database
// `db_file`), or nullopt: the directory is created if missing, a file can be
// created in it and in the database's directory, and an existing database is
// writable. Checked before the serial port is opened and readiness is
// announced: a read-only state dir got "hydrod ready" and a reset Mega, then
// exit 1 at the first write.
std::optional<std::string> state_dir_problem(const std::string& state_dir,
                                             const std::string& db_file);

class SystemdNotifier {
 public:
  explicit SystemdNotifier(boost::asio::io_context& io) : watchdog_(io) {}
  void ready();
  void status(const std::string& text);
  void reloading();
  void stopping();
  // Pings WATCHDOG=1 at half of WATCHDOG_USEC when the unit has a watchdog.
  // The ping runs on the daemon's loop, so a stuck loop stops it.
  void start_watchdog();

 private:
  void arm();
  boost::asio::steady_timer watchdog_;
  std::chrono::microseconds interval_{0};
};

}  // namespace hydro::app
