#include "hydro/app/control_server.hpp"

#include "hydro/app/rate_limit.hpp"

#include "hydro/common/json_text.hpp"

#include <grp.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/uio.h>
#include <sys/un.h>
#include <unistd.h>

#include <boost/asio/post.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/write.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <deque>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "hydro/common/reply.hpp"

namespace hydro::app {

namespace asio = boost::asio;
using local = asio::local::stream_protocol;
using nlohmann::json;

namespace {

std::runtime_error sys_error(const std::string& what, int err) {
  return std::runtime_error(what + ": " + std::strerror(err));
}

// A socket file left behind by a crashed daemon blocks bind(); one that a
// live daemon still listens on must not be stolen.
void remove_stale_socket(const std::string& path) {
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0) {
    if (errno == ENOENT) return;
    throw sys_error("control socket " + path, errno);
  }
  if (!S_ISSOCK(st.st_mode))
    throw std::runtime_error("control socket " + path +
                             ": exists and is not a socket; refusing to remove it");
  asio::io_context probe_io;
  local::socket probe(probe_io);
  boost::system::error_code ec;
  probe.connect(local::endpoint(path), ec);
  if (!ec)
    throw std::runtime_error("control socket " + path +
                             ": another daemon is listening on it");
  spdlog::info("removing stale control socket {}", path);
  if (::unlink(path.c_str()) != 0 && errno != ENOENT)
    throw sys_error("control socket " + path + ": cannot remove stale file", errno);
}

gid_t lookup_group(const std::string& name) {
  std::vector<char> buf(4096);
  struct group grp {};
  struct group* found = nullptr;
  const int rc = ::getgrnam_r(name.c_str(), &grp, buf.data(), buf.size(), &found);
  if (rc != 0) throw sys_error("socket.group \"" + name + "\"", rc);
  if (found == nullptr) throw std::runtime_error("socket.group \"" + name + "\": no such group");
  return found->gr_gid;
}

}  // namespace

class ControlServer::Session : public std::enable_shared_from_this<Session> {
 public:
  Session(ControlServer& server, local::socket socket)
      : server_(server),
        socket_(std::move(socket)),
        idle_(socket_.get_executor()),
        line_deadline_(socket_.get_executor()),
        throttle_(socket_.get_executor()) {}

  void start() {
    arm_idle_timer();
    read();
  }

  // Sends one error line, then closes once it is written; nothing more is read.
  void reject(std::string_view code, std::string message) {
    if (close_after_flush_) return;
    close_after_flush_ = true;
    send(error_reply(nullptr, code, std::move(message)));
  }

  void close() {
    if (closed_) return;
    closed_ = true;
    boost::system::error_code ignored;
    idle_.cancel();
    line_deadline_.cancel();
    throttle_.cancel();
    socket_.shutdown(local::socket::shutdown_both, ignored);
    socket_.close(ignored);
    server_.forget(shared_from_this());
  }

 private:
  void arm_idle_timer() {
    idle_.expires_after(std::chrono::seconds(server_.config_.idle_timeout_s));
    idle_.async_wait([self = shared_from_this()](const boost::system::error_code& ec) {
      if (ec || self->closed_) return;
      spdlog::debug("control socket: closing a client idle for {} s",
                    self->server_.config_.idle_timeout_s);
      self->close();
    });
  }

  // The idle timer restarts with every byte, so a client trickling one byte
  // every 20 s would hold its slot forever (16 such clients locked hydroctl
  // out). A line must therefore also complete within line_timeout_s of its
  // first byte.
  void arm_line_deadline() {
    line_deadline_.expires_after(std::chrono::seconds(server_.config_.line_timeout_s));
    line_deadline_.async_wait([self = shared_from_this()](const boost::system::error_code& ec) {
      if (ec || self->closed_ || self->line_.empty()) return;
      spdlog::warn("control socket: closing a client whose request line took over {} s",
                   self->server_.config_.line_timeout_s);
      self->reject("bad_request", "request line not completed within " +
                                      std::to_string(self->server_.config_.line_timeout_s) +
                                      " s of its first byte; closing the connection");
    });
  }

  // recvmsg rather than async_read_some: a request may come with a file
  // descriptor (PassedFd), which a plain read would close unseen.
  void read() {
    reading_ = true;
    socket_.async_wait(local::socket::wait_read,
                       [self = shared_from_this()](const boost::system::error_code& ec) {
                         self->reading_ = false;
                         if (self->closed_) return;
                         if (ec) {
                           self->close();
                           return;
                         }
                         self->receive();
                       });
  }

  void receive() {
    iovec iov{chunk_.data(), chunk_.size()};
    alignas(cmsghdr) std::array<char, CMSG_SPACE(sizeof(int) * 4)> control{};
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control.data();
    msg.msg_controllen = control.size();
    const ssize_t n = ::recvmsg(socket_.native_handle(), &msg, MSG_DONTWAIT | MSG_CMSG_CLOEXEC);
    for (cmsghdr* c = CMSG_FIRSTHDR(&msg); n >= 0 && c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
      if (c->cmsg_level != SOL_SOCKET || c->cmsg_type != SCM_RIGHTS) continue;
      const std::size_t count = (c->cmsg_len - CMSG_LEN(0)) / sizeof(int);
      for (std::size_t k = 0; k < count; ++k) {
        int fd = -1;
        std::memcpy(&fd, CMSG_DATA(c) + k * sizeof(int), sizeof fd);
        if (!passed_)
          passed_ = std::make_shared<ControlServer::PassedFd>(fd);
        else
          ::close(fd);  // one per request
      }
    }
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) {
      read();
      return;
    }
    if (n == 0) {
      // A half-close (nc -N, socat) ends the requests, not the replies:
      // every line before it was handled, so close once they are sent.
      close_after_flush_ = true;
      if (queue_.empty()) close();
      return;
    }
    if (n < 0) {
      close();
      return;
    }
    arm_idle_timer();
    input_.append(chunk_.data(), static_cast<std::size_t>(n));
    process();
  }

  // Handles buffered lines until one waits for an asynchronous reply (a
  // history query runs off the loop); replies stay in request order because
  // the next line is only read once that reply is sent.
  // At most kLinesPerTurn lines a turn and kCommandsPerS a second: the rest
  // waits in input_, and nothing more is read from the client meanwhile.
  void process() {
    if (paused_) return;
    std::size_t i = 0;
    int handled = 0;
    while (i < input_.size() && !awaiting_ && !closed_ && !close_after_flush_) {
      const char c = input_[i];
      if (c == '\n') {
        if (handled == ControlServer::kLinesPerTurn) {
          pause_for(std::chrono::steady_clock::duration::zero());
          break;
        }
        if (const auto wait = take_token()) {
          pause_for(*wait);
          break;
        }
        ++i;
        ++handled;
        handle_line();
        line_.clear();
        line_deadline_.cancel();
        continue;
      }
      ++i;
      if (line_.empty()) arm_line_deadline();
      line_.push_back(c);
      if (line_.size() >= kMaxLineBytes) {
        // Nobody can know where the next request starts inside an
        // over-long line, so the client gets the reason and is disconnected
        // (docs/socket.md).
        reject("bad_request", "request line longer than " + std::to_string(kMaxLineBytes) +
                                  " bytes (including the newline); closing the connection");
      }
    }
    input_.erase(0, i);
    if (input_.empty() && !awaiting_ && !closed_ && !close_after_flush_ && !paused_ && !reading_)
      read();
  }

  // nullopt: a request may be handled now; else how long until one may.
  std::optional<std::chrono::steady_clock::duration> take_token() {
    using namespace std::chrono;
    const auto now_ms = duration_cast<milliseconds>(steady_clock::now().time_since_epoch()).count();
    if (limit_.allow(now_ms)) return std::nullopt;
    return milliseconds(limit_.ms_until_next());
  }

  // Zero: after what the loop has queued meanwhile (a fair turn).
  void pause_for(std::chrono::steady_clock::duration wait) {
    paused_ = true;
    if (wait == std::chrono::steady_clock::duration::zero()) {
      asio::post(socket_.get_executor(), [self = shared_from_this()] {
        self->paused_ = false;
        if (!self->closed_) self->process();
      });
      return;
    }
    throttle_.expires_after(wait);
    throttle_.async_wait([self = shared_from_this()](const boost::system::error_code& ec) {
      self->paused_ = false;
      if (ec || self->closed_) return;
      self->process();
    });
  }

  void handle_line() {
    if (!line_.empty() && line_.back() == '\r') line_.pop_back();
    if (line_.find_first_not_of(" \t") == std::string::npos) return;
    auto parsed = json_text::parse(line_);
    if (!parsed.ok()) {
      send(error_reply(nullptr, "bad_request", "invalid JSON: " + parsed.error->str()));
      return;
    }
    const json& request = parsed.value;
    const json id = request.is_object() && request.contains("id") ? request["id"] : json();
    awaiting_ = true;
    idle_.cancel();  // a slow query is not an idle client
    auto answered = std::make_shared<bool>(false);
    auto reply = [weak = weak_from_this(), answered](ControlServer::Answer r) {
      auto self = weak.lock();
      if (*answered || !self) return;
      *answered = true;
      self->awaiting_ = false;
      if (self->closed_) return;
      self->arm_idle_timer();
      if (r.dumped.empty()) self->send(r.message);
      else self->send_line(std::move(r.dumped));
      // Called from inside handler_ for a synchronous reply: handle_line's
      // caller (process) goes on by itself.
      if (!self->in_handler_) self->process();
    };
    in_handler_ = true;
    try {
      server_.handler_(request, reply, std::move(passed_));
    } catch (const std::exception& e) {
      // A bug in a command must not take the daemon down with it.
      spdlog::error("control socket: command failed: {}", e.what());
      reply(error_reply(id, "internal", e.what()));
    }
    in_handler_ = false;
  }

  void send(const json& message) { send_line(json_text::dump(message)); }

  void send_line(std::string line) {
    line.push_back('\n');
    queued_bytes_ += line.size();
    if (queued_bytes_ > server_.config_.max_queued_bytes) {
      // A client that sends requests but does not read the replies would
      // otherwise grow this queue without bound.
      spdlog::warn("control socket: client not reading its replies ({} bytes queued); closing",
                   queued_bytes_);
      close();
      return;
    }
    queue_.push_back(std::move(line));
    if (queue_.size() == 1) write();
  }

  void write() {
    asio::async_write(
        socket_, asio::buffer(queue_.front()),
        [self = shared_from_this()](const boost::system::error_code& ec, std::size_t) {
          if (self->closed_) return;
          if (ec) {
            self->close();
            return;
          }
          self->queued_bytes_ -= self->queue_.front().size();
          self->queue_.pop_front();
          if (!self->queue_.empty()) {
            self->write();
          } else if (self->close_after_flush_) {
            self->close();
          }
        });
  }

  ControlServer& server_;
  local::socket socket_;
  asio::steady_timer idle_;
  asio::steady_timer line_deadline_;
  asio::steady_timer throttle_;  // the next turn, or the next token
  RateLimit limit_{ControlServer::kCommandsPerS, ControlServer::kCommandBurst};
  bool paused_ = false;
  std::array<char, 4096> chunk_{};
  ControlServer::Passed passed_;  // came with the request being read
  std::string input_;  // read, not yet handled (while a reply is awaited)
  std::string line_;
  bool reading_ = false;
  bool awaiting_ = false;
  bool in_handler_ = false;
  std::deque<std::string> queue_;
  std::size_t queued_bytes_ = 0;
  bool close_after_flush_ = false;
  bool closed_ = false;
};

ControlServer::ControlServer(asio::io_context& io, SocketConfig config, Handler handler)
    : config_(std::move(config)), handler_(std::move(handler)), acceptor_(io), accept_retry_(io) {}

ControlServer::~ControlServer() { stop(); }

ControlServer::PassedFd::~PassedFd() {
  if (fd_ >= 0) ::close(fd_);
}

void ControlServer::start() {
  const std::string& path = config_.path;
  const gid_t gid = config_.group.empty() ? static_cast<gid_t>(-1) : lookup_group(config_.group);
  remove_stale_socket(path);
  acceptor_.open(local());
  boost::system::error_code ec;
  acceptor_.bind(local::endpoint(path), ec);
  if (ec) {
    acceptor_.close();
    throw std::runtime_error("control socket " + path + ": cannot bind: " + ec.message());
  }
  // Permissions are set between bind and listen: until listen() nobody can
  // connect, so there is no window with the umask's looser mode.
  if (::chmod(path.c_str(), config_.mode) != 0 ||
      (gid != static_cast<gid_t>(-1) && ::chown(path.c_str(), static_cast<uid_t>(-1), gid) != 0)) {
    const int err = errno;
    acceptor_.close();
    ::unlink(path.c_str());
    throw sys_error("control socket " + path + ": cannot set mode/group", err);
  }
  acceptor_.listen(asio::socket_base::max_listen_connections);
  acceptor_.non_blocking(true);  // accept() below takes what waits, never blocks
  running_ = true;
  accept();
}

void ControlServer::stop() {
  if (!running_) return;
  running_ = false;
  boost::system::error_code ignored;
  acceptor_.close(ignored);
  accept_retry_.cancel();
  for (auto sessions = sessions_; auto& s : sessions) s->close();
  sessions_.clear();
  ::unlink(config_.path.c_str());
}

void ControlServer::accept() {
  acceptor_.async_accept([this](const boost::system::error_code& ec, local::socket socket) {
    if (!running_) return;
    if (!ec) {
      admit(std::move(socket));
      // Every connection already waiting is taken now, not one per turn of
      // the loop: behind busy clients a new one waited a turn for each.
      for (int n = 0; n <= config_.max_clients; ++n) {
        boost::system::error_code next_ec;
        local::socket next(acceptor_.get_executor());
        acceptor_.accept(next, next_ec);
        if (next_ec) break;
        admit(std::move(next));
      }
    } else if (ec != asio::error::operation_aborted) {
      // EMFILE and friends: keep listening rather than going deaf, but do
      // not spin on an error that repeats immediately.
      spdlog::warn("control socket: accept failed: {}", ec.message());
      accept_retry_.expires_after(std::chrono::milliseconds(200));
      accept_retry_.async_wait([this](const boost::system::error_code& wait_ec) {
        if (!wait_ec && running_) accept();
      });
      return;
    }
    accept();
  });
}

void ControlServer::admit(local::socket socket) {
  auto session = std::make_shared<Session>(*this, std::move(socket));
  sessions_.insert(session);
  if (sessions_.size() > static_cast<std::size_t>(config_.max_clients)) {
    spdlog::warn("control socket: refusing a client, {} already connected", config_.max_clients);
    session->reject("refused", "too many clients (" + std::to_string(config_.max_clients) +
                                   "); try again later");
  } else {
    session->start();
  }
}

void ControlServer::forget(const std::shared_ptr<Session>& session) { sessions_.erase(session); }

}  // namespace hydro::app
