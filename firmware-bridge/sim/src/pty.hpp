#pragma once
// The Mega's USB serial port: a pseudo-terminal master owned by mega-sim,
// its slave reachable through a symlink. A client's open of the slave (the
// moment a real Mega resets through DTR) is seen through inotify on the slave
// device, which also catches a close and reopen quicker than any poll; the
// master's POLLHUP says whether anyone holds the slave now.
#include <string>

namespace hydro::sim {

class Pty {
 public:
  // Creates the pty (raw mode) and the symlink; throws std::runtime_error.
  explicit Pty(std::string link_path);
  ~Pty();
  Pty(const Pty&) = delete;
  Pty& operator=(const Pty&) = delete;

  [[nodiscard]] int fd() const { return master_; }
  [[nodiscard]] int notify_fd() const { return notify_; }
  [[nodiscard]] const std::string& slave_path() const { return slave_; }
  // True while some process has the slave open.
  [[nodiscard]] bool client_present() const;
  // Consumes the open/close notifications; true if the slave was opened
  // while nobody held it (a new session) since the last call.
  [[nodiscard]] bool take_new_session();
  // Drops whatever the slave side had not read yet and what it had written.
  void flush() const;
  void write(const std::string& bytes) const;

 private:
  std::string link_;
  std::string slave_;
  int master_ = -1;
  int notify_ = -1;
  bool idle_ = true;  // the last notification was a close (or none yet)
};

}  // namespace hydro::sim
