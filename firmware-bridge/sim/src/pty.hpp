#pragma once
// The Mega's USB serial port: a pseudo-terminal master owned by mega-sim,
// its slave reachable through a symlink. Linux reports POLLHUP on the master
// while no process holds the slave open, which is how a client's open (the
// moment a real Mega resets through DTR) is noticed.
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
  [[nodiscard]] const std::string& slave_path() const { return slave_; }
  // True while some process has the slave open.
  [[nodiscard]] bool client_present() const;
  // Drops whatever the slave side had not read yet and what it had written.
  void flush() const;
  void write(const std::string& bytes) const;

 private:
  std::string link_;
  std::string slave_;
  int master_ = -1;
};

}  // namespace hydro::sim
