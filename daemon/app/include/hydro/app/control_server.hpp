#pragma once
// The control socket: JSON lines on a Unix stream socket (docs/socket.md).
// This class owns only the transport: framing, the 4096-byte line limit,
// JSON syntax, many clients, and protection against slow or stuck clients.
// What a request means is the Handler's business (the command dispatcher).
#include <utility>  // Boost 1.74 Asio in C++20 needs it first

#include <boost/asio/io_context.hpp>
#include <boost/asio/local/stream_protocol.hpp>
#include <boost/asio/steady_timer.hpp>
#include <nlohmann/json.hpp>

#include <cstddef>
#include <functional>
#include <memory>
#include <set>

#include "hydro/config/hydrod.hpp"

namespace hydro::app {

class ControlServer {
 public:
  // Answers a request by calling `reply` once, at once or later on the same
  // io_context (a history query replies when its worker is done). The
  // connection reads no further request until then.
  // A reply, or the line it dumps to: a worker thread that serialises a
  // big history page itself keeps even that off the loop.
  struct Answer {
    Answer(nlohmann::json m) : message(std::move(m)) {}  // NOLINT: implicit by design
    static Answer line(std::string dumped) {
      Answer a(nullptr);
      a.dumped = std::move(dumped);
      return a;
    }
    nlohmann::json message;
    std::string dumped;  // without the '\n'; used when not empty
  };
  using Reply = std::function<void(Answer reply)>;
  // A file descriptor the client passed with its request (SCM_RIGHTS):
  // `hydroctl backup FILE` opens FILE itself, as the operator, and hydrod
  // writes the archive into it, so hydrod (sandboxed: ProtectHome=,
  // ProtectSystem=strict) never opens an operator's path. Closed with the
  // last reference; a request without one gets null.
  class PassedFd {
   public:
    explicit PassedFd(int fd) : fd_(fd) {}
    ~PassedFd();
    PassedFd(const PassedFd&) = delete;
    PassedFd& operator=(const PassedFd&) = delete;
    [[nodiscard]] int get() const { return fd_; }

   private:
    int fd_;
  };
  using Passed = std::shared_ptr<PassedFd>;
  using Handler = std::function<void(const nlohmann::json& request, Reply reply, Passed passed)>;
  static constexpr std::size_t kMaxLineBytes = 4096;
  // Work per client: at most kLinesPerTurn requests before the loop runs
  // its other work (timers, the serial link, other clients), and at most
  // kCommandsPerS a second after a burst of kCommandBurst. 16 clients
  // pipelining `status` without reading held the loop for 3.7 s.
  static constexpr int kLinesPerTurn = 1;
  static constexpr double kCommandsPerS = 10;
  static constexpr double kCommandBurst = 20;

  ControlServer(boost::asio::io_context& io, SocketConfig config, Handler handler);
  ~ControlServer();
  ControlServer(const ControlServer&) = delete;
  ControlServer& operator=(const ControlServer&) = delete;

  // Removes a stale socket file, binds, applies mode and group, listens.
  // Throws std::runtime_error naming the path if another daemon is listening
  // there, the path is not a socket, or the group does not exist.
  void start();
  // Closes the listener and every connection, removes the socket file.
  void stop();
  [[nodiscard]] std::size_t client_count() const { return sessions_.size(); }

 private:
  class Session;
  void accept();
  void admit(boost::asio::local::stream_protocol::socket socket);
  void forget(const std::shared_ptr<Session>& session);

  SocketConfig config_;
  Handler handler_;
  boost::asio::local::stream_protocol::acceptor acceptor_;
  boost::asio::steady_timer accept_retry_;
  std::set<std::shared_ptr<Session>> sessions_;
  bool running_ = false;
};

}  // namespace hydro::app
