#pragma once
// Test support for the telemetry tests: a real mosquitto on a free loopback
// port, TLS material made with openssl, a paho subscriber, and an io_context
// on its own thread (Telemetry lives on it, as in hydrod).
#include <utility>

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <mqtt/async_client.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <filesystem>
#include <functional>
#include <map>
#include <future>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace hydro::telemetry::test {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

// A fresh directory under /tmp, removed at destruction.
struct TempDir {
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  fs::path path;
};

// A loopback TCP port held for the owner's lifetime. Ports come from below
// the kernel's ephemeral range, so no outgoing connection or bind(0) is handed
// one, and a lock file per port keeps parallel test processes apart: while an
// outage test has stopped its broker, the port stays its own. (A port from
// bind(0), freed at once, was once taken over by another test's broker during
// such an outage; the client then ping-ponged with a namesake over there.)
class PortLease {
 public:
  PortLease();
  ~PortLease();
  PortLease(const PortLease&) = delete;
  PortLease& operator=(const PortLease&) = delete;
  [[nodiscard]] int port() const { return port_; }

 private:
  int port_ = -1;
  int lock_fd_ = -1;
};
// Runs a shell command; throws with its output on failure.
std::string sh(const std::string& cmd);
void write_file(const fs::path& p, const std::string& text, fs::perms perms = fs::perms::owner_read | fs::perms::owner_write);

// A CA, a server certificate for 127.0.0.1/localhost signed by it, and an
// unrelated CA that the server certificate does not chain to.
struct Certs {
  explicit Certs(const fs::path& dir);
  fs::path ca, server_cert, server_key, other_ca;
};

struct BrokerOptions {
  bool tls = false;
  const Certs* certs = nullptr;
  std::vector<std::pair<std::string, std::string>> users;  // empty: anonymous allowed
};

// mosquitto with persistence in its own temp dir; restartable on the same port.
class Broker {
 public:
  explicit Broker(BrokerOptions o = {});
  ~Broker();
  Broker(const Broker&) = delete;
  Broker& operator=(const Broker&) = delete;
  void start();
  void stop();  // SIGTERM: saves persistent sessions
  [[nodiscard]] int port() const { return port_.port(); }
  [[nodiscard]] std::string url() const;  // mqtt://127.0.0.1:port or mqtts://...
  [[nodiscard]] std::string log() const;

 private:
  BrokerOptions opts_;
  TempDir dir_;
  PortLease port_;
  pid_t pid_ = -1;
};

struct ClientOptions {
  std::string client_id;  // empty: random, clean session
  std::string username, password;
  std::string ca_file;    // set for TLS
};

// A subscriber/publisher used by the tests to look at what the broker carries.
class Client {
 public:
  Client(const std::string& url, ClientOptions o = {});
  ~Client();
  void subscribe(const std::string& filter, int qos = 1);
  void publish(const std::string& topic, const std::string& payload, int qos = 1,
               bool retain = false);
  // Next message whose topic equals `topic` (others are kept for later).
  std::optional<mqtt::const_message_ptr> wait(const std::string& topic,
                                              std::chrono::milliseconds timeout = 10s);
  // Every message on `topic` that arrives within `quiet` of the previous one.
  std::vector<std::string> drain(const std::string& topic, std::chrono::milliseconds quiet = 1s);
  // Every retained message the broker delivers on the subscriptions (topic ->
  // payload), collected until nothing arrives for `quiet`.
  std::map<std::string, std::string> retained(std::chrono::milliseconds quiet = 1s);

 private:
  std::unique_ptr<mqtt::async_client> cli_;
  std::vector<mqtt::const_message_ptr> pending_;
};

// The daemon's loop on a thread; run() executes on it and returns the result.
class IoThread {
 public:
  IoThread();
  ~IoThread();
  template <class F>
  auto run(F f) -> decltype(f()) {
    std::packaged_task<decltype(f())()> task(std::move(f));
    auto fut = task.get_future();
    boost::asio::post(io, [&task] { task(); });
    if (fut.wait_for(10s) != std::future_status::ready)
      throw std::runtime_error("io_context did not run the task within 10 s");
    return fut.get();
  }
  boost::asio::io_context io;

 private:
  boost::asio::executor_work_guard<boost::asio::io_context::executor_type> guard_;
  std::thread thread_;
};

// Polls `pred` until true or timeout.
bool eventually(const std::function<bool()>& pred, std::chrono::milliseconds timeout = 15s);

}  // namespace hydro::telemetry::test

#include "hydro/config/telemetry.hpp"
namespace hydro::telemetry::test {
// Parses {"mqtt":{...},"blynk":{...}}; throws with every issue on error.
TelemetryConfig parse_config(const nlohmann::json& root);
}  // namespace hydro::telemetry::test

namespace hydro::telemetry::test {
// telemetry_probe as a child process (path from the build: HYDRO_TELEMETRY_PROBE).
class Probe {
 public:
  Probe(const fs::path& config_file, const fs::path& state_dir);
  ~Probe();
  void send(const nlohmann::json& line);
  // Next output line carrying `key`.
  std::optional<nlohmann::json> read(const std::string& key, std::chrono::milliseconds timeout = 10s);
  nlohmann::json health();  // round trip: everything sent before has been handled
  void kill9();

 private:
  pid_t pid_ = -1;
  int in_ = -1, out_ = -1;
  std::string buf_;
};
}  // namespace hydro::telemetry::test
