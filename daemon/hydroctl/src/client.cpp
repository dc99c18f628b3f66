#include "hydro/cli/client.hpp"

#include "hydro/common/json_text.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace hydro::cli {

namespace {

class Fd {
 public:
  explicit Fd(int fd) : fd_(fd) {}
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  [[nodiscard]] int get() const { return fd_; }

 private:
  int fd_;
};

std::string errno_text() { return std::strerror(errno); }

// A connected socket to hydrod at `path`, or Unreachable saying why.
void connect_to(const Fd& fd, const std::string& path) {
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (path.size() >= sizeof addr.sun_path) throw Unreachable(path + ": socket path too long");
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  if (fd.get() < 0) throw Unreachable("socket: " + errno_text());
  if (::connect(fd.get(), reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    const int e = errno;
    std::string hint;
    if (e == ENOENT || e == ECONNREFUSED) hint = " (is hydrod running? see --socket)";
    if (e == EACCES) hint = " (is your user in hydrod's socket group?)";
    throw Unreachable("cannot connect to hydrod at " + path + ": " + std::strerror(e) + hint);
  }
}

// Sends the whole line. A server that refuses us (too many clients) writes
// its reason and closes, so the send may fail with EPIPE: the error is
// returned, not thrown, so that the reason is read before the broken pipe is
// reported.
// `pass_fd`, when not -1, goes with the line's first byte (SCM_RIGHTS).
std::string send_line(const Fd& fd, const std::string& line, const std::string& path, int pass_fd) {
  for (std::size_t sent = 0; sent < line.size();) {
    ssize_t n = 0;
    if (sent == 0 && pass_fd >= 0) {
      iovec iov{const_cast<char*>(line.data()), line.size()};
      alignas(cmsghdr) char control[CMSG_SPACE(sizeof(int))] = {};
      msghdr msg{};
      msg.msg_iov = &iov;
      msg.msg_iovlen = 1;
      msg.msg_control = control;
      msg.msg_controllen = sizeof control;
      cmsghdr* c = CMSG_FIRSTHDR(&msg);
      c->cmsg_level = SOL_SOCKET;
      c->cmsg_type = SCM_RIGHTS;
      c->cmsg_len = CMSG_LEN(sizeof(int));
      std::memcpy(CMSG_DATA(c), &pass_fd, sizeof pass_fd);
      n = ::sendmsg(fd.get(), &msg, MSG_NOSIGNAL);
    } else {
      n = ::send(fd.get(), line.data() + sent, line.size() - sent, MSG_NOSIGNAL);
    }
    if (n < 0) {
      if (errno == EINTR) continue;
      return "sending to hydrod at " + path + ": " + errno_text();
    }
    sent += static_cast<std::size_t>(n);
  }
  return {};
}

// The first line hydrod writes back, within `timeout`.
std::string read_line(const Fd& fd, const std::string& path, std::chrono::milliseconds timeout,
                      const std::string& send_error) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  std::string buf;
  char chunk[65536];
  std::size_t nl = std::string::npos;
  while ((nl = buf.find('\n')) == std::string::npos) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      throw ProtocolError("hydrod at " + path + " did not answer within " +
                          std::to_string(timeout.count()) + " ms");
    }
    pollfd p{fd.get(), POLLIN, 0};
    const int pr = ::poll(&p, 1, static_cast<int>(left.count()));
    if (pr < 0 && errno == EINTR) continue;
    if (pr < 0) throw ProtocolError("poll: " + errno_text());
    if (pr == 0) continue;
    const ssize_t n = ::recv(fd.get(), chunk, sizeof chunk, 0);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0 && !send_error.empty()) throw ProtocolError(send_error);
    if (n < 0) throw ProtocolError("reading from hydrod at " + path + ": " + errno_text());
    if (n == 0) throw ProtocolError("hydrod at " + path + " closed the connection without a reply");
    buf.append(chunk, static_cast<std::size_t>(n));
  }
  buf.resize(nl);
  return buf;
}

// The reply to request `id` in the socket schema (docs/socket.md).
nlohmann::json checked_reply(const std::string& line, int id) {
  nlohmann::json reply = json_text::parse(line).value;
  if (!reply.is_object() || !reply.contains("ok") || !reply["ok"].is_boolean()) {
    throw ProtocolError("hydrod sent a reply that is not in the socket schema: " +
                        line.substr(0, std::min<std::size_t>(line.size(), 200)));
  }
  // An error with id null answers no request in particular: the server
  // refused the connection itself (too many clients, a line too long or too
  // slow). Its reason is the answer.
  const bool connection_refusal =
      !reply["ok"].get<bool>() && reply.value("id", nlohmann::json()).is_null();
  if (!connection_refusal && reply.value("id", nlohmann::json()) != nlohmann::json(id)) {
    throw ProtocolError("hydrod answered request " + reply.value("id", nlohmann::json()).dump() +
                        ", expected " + std::to_string(id));
  }
  if (reply["ok"].get<bool>() ? !reply.contains("result")
                              : !(reply.contains("error") && reply["error"].is_object())) {
    throw ProtocolError("hydrod sent a reply without " +
                        std::string(reply["ok"].get<bool>() ? "result" : "error"));
  }
  return reply;
}

}  // namespace

Client::Client(std::string socket_path, std::chrono::milliseconds timeout)
    : path_(std::move(socket_path)), timeout_(timeout) {}

nlohmann::json Client::request(nlohmann::json req, int pass_fd) {
  const int id = next_id_++;
  req["id"] = id;
  // Arguments are outside text: a byte that is not UTF-8 must not throw here.
  const std::string line = json_text::dump(req) + "\n";
  if (line.size() > kMaxRequestBytes) {
    throw ProtocolError("request is " + std::to_string(line.size()) +
                        " bytes; the socket accepts at most 4096");
  }
  const Fd fd(::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0));
  connect_to(fd, path_);
  const std::string send_error = send_line(fd, line, path_, pass_fd);
  return checked_reply(read_line(fd, path_, timeout_, send_error), id);
}

}  // namespace hydro::cli
