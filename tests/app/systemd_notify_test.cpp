// Issue 25, "Logs and systemd": under systemd, stderr is the journal's stream
// (JOURNAL_STREAM names its device:inode) and each line must carry its syslog
// priority, or `journalctl -p warning` misses hydrod's warnings; RELOADING=1
// must carry MONOTONIC_USEC for Type=notify-reload. Both are checked on a
// real hydrod, as systemd would start it: NOTIFY_SOCKET is a datagram socket
// this test reads, and stderr a file whose inode JOURNAL_STREAM names.
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <time.h>

#include <gtest/gtest.h>

#include <cstdlib>
#include <regex>
#include <string>

#include "hydro/app/service.hpp"
#include "hydrod_process.hpp"

namespace hydro::apptest {
namespace {

// The notify socket systemd would listen on.
class NotifySocket {
 public:
  explicit NotifySocket(const std::string& path) : fd_(::socket(AF_UNIX, SOCK_DGRAM, 0)) {
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    path.copy(addr.sun_path, sizeof(addr.sun_path) - 1);
    if (fd_ < 0 || ::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0)
      throw std::runtime_error("cannot bind " + path);
  }
  ~NotifySocket() { ::close(fd_); }
  NotifySocket(const NotifySocket&) = delete;
  NotifySocket& operator=(const NotifySocket&) = delete;

  // The next datagram containing `needle`, or "" after `timeout`.
  std::string wait_for(const std::string& needle, std::chrono::seconds timeout) const {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      timeval tv{0, 200'000};
      ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
      char buf[4096];
      const auto n = ::recv(fd_, buf, sizeof(buf), 0);
      if (n <= 0) continue;
      std::string msg(buf, static_cast<std::size_t>(n));
      if (msg.find(needle) != std::string::npos) return msg;
    }
    return {};
  }

 private:
  int fd_;
};

std::uint64_t monotonic_usec() {
  timespec now{};
  ::clock_gettime(CLOCK_MONOTONIC, &now);
  return static_cast<std::uint64_t>(now.tv_sec) * 1'000'000 +
         static_cast<std::uint64_t>(now.tv_nsec) / 1000;
}

TEST(Systemd, JournalStreamNamesOnlyItsOwnFile) {
  const auto dir = make_temp_dir("hydro-jstream");
  const int fd = ::open((dir + "/f").c_str(), O_WRONLY | O_CREAT, 0600);
  struct stat st {};
  ASSERT_EQ(::fstat(fd, &st), 0);
  const auto id = std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino);
  EXPECT_TRUE(app::journal_stream_is(id.c_str(), fd));
  EXPECT_FALSE(app::journal_stream_is(nullptr, fd));
  EXPECT_FALSE(app::journal_stream_is("", fd));
  EXPECT_FALSE(app::journal_stream_is((id + "x").c_str(), fd));
  EXPECT_FALSE(app::journal_stream_is((std::to_string(st.st_dev) + ":" +
                                       std::to_string(st.st_ino + 1)).c_str(), fd));
  ::close(fd);
  fs::remove_all(dir);
}

TEST(Systemd, UnderTheJournalLinesCarryTheirPriorityAndReloadsTheirTime) {
  const auto dir = make_temp_dir("hydro-notify");
  NotifySocket notify(dir + "/notify");
  // hydrod appends to this file: the same inode JOURNAL_STREAM names.
  const int log_fd = ::open((dir + "/hydrod.log").c_str(), O_WRONLY | O_CREAT, 0644);
  struct stat st {};
  ASSERT_EQ(::fstat(log_fd, &st), 0);
  ::close(log_fd);
  ::setenv("NOTIFY_SOCKET", (dir + "/notify").c_str(), 1);
  ::setenv("JOURNAL_STREAM", (std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino)).c_str(), 1);
  // No Mega at the port: hydrod runs with the link down, and warns about it.
  HydrodProcess d(dir, {{"log", {{"level", "info"}}}});
  ::unsetenv("NOTIFY_SOCKET");
  ::unsetenv("JOURNAL_STREAM");

  EXPECT_NE(notify.wait_for("READY=1", 10s), "");
  const auto before = monotonic_usec();
  d.signal(SIGHUP);
  const auto reloading = notify.wait_for("RELOADING=1", 10s);
  std::smatch m;
  ASSERT_TRUE(std::regex_search(reloading, m, std::regex("MONOTONIC_USEC=([0-9]+)"))) << reloading;
  const auto usec = std::stoull(m[1]);
  EXPECT_GE(usec, before);
  EXPECT_LE(usec, monotonic_usec());
  EXPECT_NE(notify.wait_for("READY=1", 10s), "") << "no READY=1 after the reload";

  // Wait until a warning is written (the missing port), then check every line.
  std::string log;
  for (int i = 0; i < 50 && log.find("<4>") == std::string::npos; ++i) {
    std::this_thread::sleep_for(100ms);
    log = d.log();
  }
  EXPECT_NE(log.find("<6>"), std::string::npos) << log;
  EXPECT_NE(log.find("<4>"), std::string::npos) << log;
  std::istringstream lines(log);
  for (std::string line; std::getline(lines, line);)
    EXPECT_TRUE(std::regex_match(line, std::regex("<[2-7]>[^<].*"))) << line;
  EXPECT_EQ(d.stop(), 0);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace hydro::apptest
