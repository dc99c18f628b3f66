#include "pty.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/inotify.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <stdexcept>

namespace hydro::sim {

namespace {

[[noreturn]] void fail(const std::string& what) { throw std::runtime_error(what + ": " + std::strerror(errno)); }

}  // namespace

Pty::Pty(std::string link_path) : link_(std::move(link_path)) {
  master_ = posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (master_ < 0) fail("posix_openpt");
  if (grantpt(master_) != 0 || unlockpt(master_) != 0) fail("grantpt/unlockpt");
  const char* name = ptsname(master_);
  if (name == nullptr) fail("ptsname");
  slave_ = name;
  // Raw mode is set on the slave once; it sticks while the master is open.
  const int slave = ::open(slave_.c_str(), O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (slave < 0) fail("open " + slave_);
  termios tio{};
  if (tcgetattr(slave, &tio) != 0) fail("tcgetattr");
  cfmakeraw(&tio);
  cfsetspeed(&tio, B115200);
  if (tcsetattr(slave, TCSANOW, &tio) != 0) fail("tcsetattr");
  ::close(slave);
  notify_ = inotify_init1(IN_NONBLOCK | IN_CLOEXEC);
  if (notify_ < 0 || inotify_add_watch(notify_, slave_.c_str(), IN_OPEN | IN_CLOSE) < 0) fail("inotify " + slave_);

  std::error_code ec;
  if (std::filesystem::is_symlink(std::filesystem::symlink_status(link_, ec))) {
    std::filesystem::remove(link_, ec);
  } else if (std::filesystem::exists(link_, ec)) {
    ::close(notify_);
    ::close(master_);
    throw std::runtime_error("--pty " + link_ + " exists and is not a symlink; refusing to replace it");
  }
  if (::symlink(slave_.c_str(), link_.c_str()) != 0) {
    const int saved = errno;
    ::close(notify_);
    ::close(master_);
    errno = saved;
    fail("symlink " + link_);
  }
}

Pty::~Pty() {
  ::unlink(link_.c_str());
  ::close(notify_);
  ::close(master_);
}

bool Pty::take_new_session() {
  bool opened = false;
  alignas(inotify_event) char buf[4096];
  ssize_t n = 0;
  while ((n = ::read(notify_, buf, sizeof(buf))) > 0) {
    for (ssize_t off = 0; off < n;) {
      inotify_event event{};
      std::memcpy(&event, buf + off, sizeof(event));
      if ((event.mask & IN_OPEN) != 0 && idle_) opened = true;
      if ((event.mask & IN_OPEN) != 0) idle_ = false;
      if ((event.mask & IN_CLOSE) != 0) idle_ = true;
      off += static_cast<ssize_t>(sizeof(inotify_event) + event.len);
    }
  }
  return opened;
}

bool Pty::client_present() const {
  pollfd p{master_, POLLIN, 0};
  if (::poll(&p, 1, 0) < 0) return false;
  return (p.revents & POLLHUP) == 0;
}

void Pty::flush() const { tcflush(master_, TCIOFLUSH); }

void Pty::write(const std::string& bytes) const {
  // Like a USB serial chip with nobody reading: bytes beyond the kernel's
  // buffer are lost, the firmware never blocks.
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(master_, bytes.data() + done, bytes.size() - done);
    if (n <= 0) return;
    done += static_cast<std::size_t>(n);
  }
}

}  // namespace hydro::sim
