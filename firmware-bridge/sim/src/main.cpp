// mega-sim: the hydro-bridge firmware in simavr against the reservoir model.
// One thread: run the AVR in slices of simulated time, paced against the
// wall clock, and service the pty and the control channels between slices.
#include <fcntl.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <ctime>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <list>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hydro/common/json_text.hpp"
#include "hydro/common/version.hpp"

#include "board.hpp"
#include "options.hpp"
#include "hydro/sim/plant.hpp"
#include "pty.hpp"

namespace hydro::sim {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

constexpr std::uint64_t kSliceCycles = kClockHz / 1000;  // 1 ms of AVR time
constexpr std::size_t kMaxControlLine = 65'536;
constexpr std::uint64_t kMaxLagCycles = kClockHz / 50;  // 20 ms

struct Client {
  int in_fd;
  int out_fd;
  bool owns_fds;
  std::string in;
  std::optional<double> waiting_until_s;  // a "wait" holds the client's later lines
  json wait_request;
  bool closed = false;
};

class Simulator {
 public:
  Simulator(Options options, int control_out_fd)
      : options_(std::move(options)), plant_(options_.plant), pty_(options_.pty),
        board_(options_.elf, options_.active_low, plant_) {
    plant_.tx_sink = [this](std::uint8_t byte) {
      if (client_present_) tx_.push_back(static_cast<char>(byte));
    };
    if (options_.read_stdin) clients_.push_back(Client{STDIN_FILENO, control_out_fd, false, {}, {}, {}});
    if (options_.control) listen_control(*options_.control);
  }

  ~Simulator() {
    for (auto& c : clients_)
      if (c.owns_fds) ::close(c.in_fd);
    if (listen_fd_ >= 0) {
      ::close(listen_fd_);
      ::unlink(options_.control->c_str());
    }
  }

  int run() {
    std::fprintf(stderr, "mega-sim: %s on %s -> %s%s%s, speed %g%s\n", options_.elf.c_str(), options_.pty.c_str(),
                 pty_.slave_path().c_str(), options_.control ? ", control " : "",
                 options_.control ? options_.control->c_str() : "", options_.speed,
                 options_.speed == 0 ? " (unpaced)" : "x");
    anchor();
    started_ = Clock::now();
    while (!quit_ && g_stop == 0) {
      const auto target = next_target();
      if (target) {
        if (!board_.run_until(*target)) {
          std::fprintf(stderr, "mega-sim: the AVR core stopped (crash or sleep with interrupts off)\n");
          return 1;
        }
        plant_.advance(board_.time_s());
      }
      flush_tx();
      service_io(target ? 0 : wait_ms());
      finish_waits();
    }
    return 0;
  }

 private:
  void anchor() {
    anchor_wall_ = Clock::now();
    anchor_cycle_ = board_.cycles();
  }

  // Cycle to run to next, or nullopt when the paced sim is ahead of the clock.
  std::optional<std::uint64_t> next_target() {
    const std::uint64_t now = board_.cycles();
    std::uint64_t target = now + kSliceCycles;
    if (options_.speed > 0) {
      const double wall_s = std::chrono::duration<double>(Clock::now() - anchor_wall_).count();
      const auto allowed = anchor_cycle_ + static_cast<std::uint64_t>(wall_s * options_.speed * kClockHz);
      // Behind by more than a blip (a slow or busy machine): run flat out
      // from here instead of bursting later, which would squeeze the
      // firmware's timing against the host's wall-clock timeouts.
      if (allowed > now + kMaxLagCycles) anchor();
      if (allowed <= now) return std::nullopt;
      target = std::min(target, allowed);
    }
    if (const auto rx = board_.next_rx_cycle(); rx && *rx > now) target = std::min(target, *rx);
    return target;
  }

  int wait_ms() const {
    const double slice_s = static_cast<double>(kSliceCycles) / kClockHz / options_.speed;
    return std::clamp(static_cast<int>(slice_s * 1000.0), 1, 10);
  }

  void listen_control(const std::string& path) {
    sockaddr_un addr{};
    if (path.size() >= sizeof(addr.sun_path)) throw std::runtime_error("--control path too long: " + path);
    listen_fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (listen_fd_ < 0) throw std::runtime_error(std::string("socket: ") + std::strerror(errno));
    addr.sun_family = AF_UNIX;
    std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
    ::unlink(path.c_str());
    if (::bind(listen_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0 || ::listen(listen_fd_, 8) != 0)
      throw std::runtime_error("--control " + path + ": " + std::strerror(errno));
  }

  void flush_tx() {
    if (tx_.empty()) return;
    pty_.write(tx_);
    tx_.clear();
  }

  void check_client() {
    const bool opened = pty_.take_new_session();
    const bool present = pty_.client_present();
    if (opened) {
      // The Mega's DTR auto-reset: opening the port reboots the board.
      pty_.flush();
      board_.drop_rx();
      plant_.log_event(board_.time_s(), {{"kind", "pty"}, {"client", "open"}});
      board_.reset(ResetCause::external);
    } else if (client_present_ && !present) {
      board_.drop_rx();
      plant_.log_event(board_.time_s(), {{"kind", "pty"}, {"client", "closed"}});
    }
    client_present_ = present;
  }

  void service_io(int timeout_ms) {
    check_client();
    std::vector<pollfd> fds;
    fds.push_back({pty_.notify_fd(), POLLIN, 0});
    if (client_present_) fds.push_back({pty_.fd(), POLLIN, 0});
    if (listen_fd_ >= 0) fds.push_back({listen_fd_, POLLIN, 0});
    for (auto& c : clients_)
      if (!c.closed) fds.push_back({c.in_fd, POLLIN, 0});
    if (::poll(fds.data(), fds.size(), timeout_ms) <= 0) return;
    for (const auto& p : fds) {
      if (p.revents == 0) continue;
      if (p.fd == pty_.notify_fd()) {
        check_client();
      } else if (p.fd == pty_.fd()) {
        read_pty();
      } else if (p.fd == listen_fd_) {
        accept_client();
      } else {
        for (auto& c : clients_)
          if (c.in_fd == p.fd && !c.closed) read_client(c);
      }
    }
    clients_.remove_if([](const Client& c) {
      if (c.closed && c.owns_fds) ::close(c.in_fd);
      return c.closed;
    });
  }

  void read_pty() {
    char buf[512];
    const ssize_t n = ::read(pty_.fd(), buf, sizeof(buf));
    if (n > 0) board_.queue_rx(std::string(buf, static_cast<std::size_t>(n)));
  }

  void accept_client() {
    const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd >= 0) clients_.push_back(Client{fd, fd, true, {}, {}, {}});
  }

  void read_client(Client& c) {
    char buf[4096];
    const ssize_t n = ::read(c.in_fd, buf, sizeof(buf));
    if (n <= 0) {
      if (n < 0 && (errno == EAGAIN || errno == EINTR)) return;
      c.closed = true;  // EOF on stdin just ends stdin control
      return;
    }
    c.in.append(buf, static_cast<std::size_t>(n));
    handle_lines(c);
  }

  void handle_lines(Client& c) {
    while (!c.waiting_until_s && !quit_) {
      const auto nl = c.in.find('\n');
      if (nl == std::string::npos) {
        if (c.in.size() > kMaxControlLine) {
          reply(c, {{"ok", false}, {"error", "control line longer than 65536 bytes"}});
          c.in.clear();
        }
        return;
      }
      const std::string line = c.in.substr(0, nl);
      c.in.erase(0, nl + 1);
      if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
      handle(c, line);
    }
  }

  void handle(Client& c, const std::string& line) {
    auto parsed = hydro::json_text::parse(line);
    if (!parsed.ok()) {
      reply(c, {{"ok", false}, {"error", "not JSON: " + parsed.error->str()}});
      return;
    }
    const json request = std::move(parsed.value);
    if (!request.is_object() || !request.contains("cmd") || !request["cmd"].is_string()) {
      reply(c, {{"ok", false}, {"error", "a request is a JSON object with a string \"cmd\""}}, request);
      return;
    }
    json body = request;
    body.erase("id");
    const auto cmd = body["cmd"].get<std::string>();
    const double now = board_.time_s();
    if (cmd == "quit") {
      reply(c, {{"ok", true}}, request);
      quit_ = true;
    } else if (cmd == "reset") {
      board_.reset(ResetCause::external);
      reply(c, with_run_info(plant_.state(board_.time_s())), request);
    } else if (cmd == "wait") {
      start_wait(c, body, request, now);
    } else {
      reply(c, with_run_info(plant_.control(body, now)), request);
    }
  }

  // Every reply that carries the plant state also says how the run goes.
  json with_run_info(json r) const {
    if (!r.value("ok", false) || !r.contains("sim_time_s")) return r;
    r["speed"] = options_.speed;
    r["wall_time_s"] = std::chrono::duration<double>(Clock::now() - started_).count();
    r["cpu_time_s"] = static_cast<double>(std::clock()) / CLOCKS_PER_SEC;
    r["pty_client"] = client_present_;
    return r;
  }

  void start_wait(Client& c, const json& body, const json& request, double now) {
    // {"cmd":"wait","sim_time_s":T} or {"cmd":"wait","for_s":D}: the reply
    // (the plant state) comes once simulated time reaches T / now + D.
    const bool absolute = body.contains("sim_time_s");
    const bool relative = body.contains("for_s");
    const auto& v = absolute ? body["sim_time_s"] : relative ? body["for_s"] : body["cmd"];
    if (body.size() != 2 || absolute == relative || !v.is_number() || v.get<double>() < 0) {
      reply(c, {{"ok", false}, {"error", "wait takes one of sim_time_s or for_s, a number >= 0"}}, request);
      return;
    }
    c.waiting_until_s = absolute ? v.get<double>() : now + v.get<double>();
    c.wait_request = request;
  }

  void finish_waits() {
    const double now = board_.time_s();
    for (auto& c : clients_) {
      if (!c.waiting_until_s || *c.waiting_until_s > now || c.closed) continue;
      c.waiting_until_s.reset();
      reply(c, with_run_info(plant_.state(now)), c.wait_request);
      handle_lines(c);
    }
  }

  static void reply(Client& c, json r, const json& request = json()) {
    if (request.is_object() && request.contains("id")) r["id"] = request["id"];
    const std::string text = r.dump() + "\n";
    std::size_t done = 0;
    while (done < text.size()) {
      const ssize_t n = ::write(c.out_fd, text.data() + done, text.size() - done);
      if (n > 0) {
        done += static_cast<std::size_t>(n);
      } else if (n < 0 && errno == EAGAIN) {
        pollfd p{c.out_fd, POLLOUT, 0};
        if (::poll(&p, 1, 1000) <= 0) break;
      } else {
        c.closed = true;
        break;
      }
    }
  }

  Options options_;
  Plant plant_;
  Pty pty_;
  Board board_;
  int listen_fd_ = -1;
  std::list<Client> clients_;
  std::string tx_;
  bool client_present_ = false;
  bool quit_ = false;
  Clock::time_point anchor_wall_;
  Clock::time_point started_;
  std::uint64_t anchor_cycle_ = 0;
};

}  // namespace
}  // namespace hydro::sim

int main(int argc, char** argv) {
  if (hydro::version::requested(argc, argv)) return hydro::version::print("mega-sim");
  using namespace hydro::sim;
  std::optional<Options> options;
  try {
    options = parse_options(std::vector<std::string>(argv + 1, argv + argc));
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "mega-sim: %s\n", e.what());
    return 2;
  }
  if (!options) {
    std::fputs(usage().c_str(), stdout);
    return 0;
  }
  // Control replies own stdout; simavr prints to stdout too, so that goes
  // to stderr instead.
  const int control_out = ::dup(STDOUT_FILENO);
  ::dup2(STDERR_FILENO, STDOUT_FILENO);
  std::signal(SIGPIPE, SIG_IGN);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  try {
    Simulator sim(std::move(*options), control_out);
    return sim.run();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mega-sim: %s\n", e.what());
    return 1;
  }
}
