#pragma once
// The client side of hydrod's control socket (docs/socket.md): one request,
// one reply, one connection.
#include <chrono>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

namespace hydro::cli {

// Nobody listens at the socket path (daemon not running, wrong --socket,
// no permission to connect): exit code 3.
class Unreachable : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};
// The daemon answered, but not in the schema, or stopped answering.
class ProtocolError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Client {
 public:
  static constexpr std::size_t kMaxRequestBytes = 4096;
  Client(std::string socket_path, std::chrono::milliseconds timeout);
  // Sends {"id":..,"cmd":..,...} and returns the whole reply object (with
  // "ok"). Throws Unreachable or ProtocolError. `pass_fd`, when not -1, is
  // sent with the request (SCM_RIGHTS): `backup` writes into it.
  nlohmann::json request(nlohmann::json request, int pass_fd = -1);
  [[nodiscard]] const std::string& socket_path() const { return path_; }

 private:
  std::string path_;
  std::chrono::milliseconds timeout_;
  int next_id_ = 1;
};

}  // namespace hydro::cli
