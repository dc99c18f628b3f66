#pragma once
// Test helper: a blocking control-socket client, the way hydroctl or socat
// talks to the daemon.
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <cstring>
#include <optional>
#include <string>

namespace hydro::apptest {

using nlohmann::json;

class Client {
 public:
  explicit Client(const std::string& path) {
    fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, path.c_str(), sizeof(addr.sun_path) - 1);
    connected_ = ::connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0;
  }
  ~Client() { ::close(fd_); }
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;
  [[nodiscard]] bool connected() const { return connected_; }

  bool send(const std::string& bytes) {
    std::size_t off = 0;
    while (off < bytes.size()) {
      const auto n = ::send(fd_, bytes.data() + off, bytes.size() - off, MSG_NOSIGNAL);
      if (n <= 0) return false;
      off += static_cast<std::size_t>(n);
    }
    return true;
  }
  // One reply line, or nullopt on EOF / timeout.
  std::optional<std::string> line(int timeout_ms = 10000) {
    for (;;) {
      if (auto nl = buf_.find('\n'); nl != std::string::npos) {
        auto out = buf_.substr(0, nl);
        buf_.erase(0, nl + 1);
        return out;
      }
      if (!fill(timeout_ms)) return std::nullopt;
    }
  }
  std::optional<json> reply(int timeout_ms = 10000) {
    auto l = line(timeout_ms);
    if (!l) return std::nullopt;
    return json::parse(*l);
  }
  // What `nc -N` and socat do after their input: no more requests, replies still wanted.
  bool shutdown_write() { return ::shutdown(fd_, SHUT_WR) == 0; }
  // True when the server closed the connection (EOF) within the timeout.
  bool closed_by_server(int timeout_ms = 10000) {
    while (fill(timeout_ms)) buf_.clear();
    return eof_;
  }

 private:
  bool fill(int timeout_ms) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, timeout_ms) <= 0) return false;
    char chunk[65536];
    const auto n = ::recv(fd_, chunk, sizeof(chunk), 0);
    if (n <= 0) {
      eof_ = true;
      return false;
    }
    buf_.append(chunk, static_cast<std::size_t>(n));
    return true;
  }
  int fd_ = -1;
  bool connected_ = false;
  bool eof_ = false;
  std::string buf_;
};

}  // namespace hydro::apptest
