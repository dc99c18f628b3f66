#include "support.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>

namespace hydro::telemetry::test {

TempDir::TempDir() {
  std::string tmpl = (fs::temp_directory_path() / "hydro-tel-XXXXXX").string();
  if (::mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
  path = tmpl;
}
TempDir::~TempDir() {
  std::error_code ec;
  fs::remove_all(path, ec);
}

namespace {
// The low end of the kernel's ephemeral port range (32768 by default).
int ephemeral_low() {
  std::ifstream f("/proc/sys/net/ipv4/ip_local_port_range");
  int low = 32768;
  f >> low;
  return low;
}

bool can_bind(int port) {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  const int one = 1;
  ::setsockopt(s, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);  // as mosquitto binds
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  const bool ok = ::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  ::close(s);
  return ok;
}
}  // namespace

PortLease::PortLease() {
  const int high = ephemeral_low();
  const int low = high - 12000;
  const fs::path locks = fs::temp_directory_path() / "hydro-test-ports";
  fs::create_directories(locks);
  fs::permissions(locks, fs::perms::all, fs::perm_options::add);
  std::mt19937 rng(std::random_device{}());
  const int first = std::uniform_int_distribution<int>(low, high - 1)(rng);
  for (int i = 0; i < high - low; ++i) {
    const int port = low + (first - low + i) % (high - low);
    const int fd =
        ::open((locks / std::to_string(port)).c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0666);
    if (fd < 0) continue;
    if (::flock(fd, LOCK_EX | LOCK_NB) == 0 && can_bind(port)) {
      port_ = port;
      lock_fd_ = fd;
      return;
    }
    ::close(fd);
  }
  throw std::runtime_error("no free loopback port in " + std::to_string(low) + "-" +
                           std::to_string(high - 1));
}

PortLease::~PortLease() {
  if (lock_fd_ >= 0) ::close(lock_fd_);  // releases the flock
}

std::string sh(const std::string& cmd) {
  std::string out;
  FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  if (p == nullptr) throw std::runtime_error("popen failed: " + cmd);
  std::array<char, 512> buf{};
  while (std::fgets(buf.data(), static_cast<int>(buf.size()), p) != nullptr) out += buf.data();
  if (::pclose(p) != 0) throw std::runtime_error("command failed: " + cmd + "\n" + out);
  return out;
}

void write_file(const fs::path& p, const std::string& text, fs::perms perms) {
  {
    std::ofstream f(p, std::ios::binary | std::ios::trunc);
    f << text;
  }
  fs::permissions(p, perms, fs::perm_options::replace);
}

Certs::Certs(const fs::path& dir)
    : ca(dir / "ca.crt"),
      server_cert(dir / "server.crt"),
      server_key(dir / "server.key"),
      other_ca(dir / "other-ca.crt") {
  const std::string d = dir.string();
  write_file(dir / "san.ext", "subjectAltName=IP:127.0.0.1,DNS:localhost\n");
  sh("cd " + d +
     " && openssl req -x509 -newkey rsa:2048 -nodes -days 2 -subj /CN=hydro-test-ca"
     " -keyout ca.key -out ca.crt"
     " && openssl req -newkey rsa:2048 -nodes -subj /CN=localhost -keyout server.key -out server.csr"
     " && openssl x509 -req -in server.csr -CA ca.crt -CAkey ca.key -CAcreateserial -days 2"
     " -extfile san.ext -out server.crt"
     " && openssl req -x509 -newkey rsa:2048 -nodes -days 2 -subj /CN=other-ca"
     " -keyout other-ca.key -out other-ca.crt");
}

Broker::Broker(BrokerOptions o) : opts_(std::move(o)), port_() {
  std::ostringstream conf;
  // As root mosquitto would drop to user mosquitto, which cannot read our temp dir.
  if (::geteuid() == 0) conf << "user root\n";
  conf << "listener " << port() << " 127.0.0.1\n"
       << "persistence true\npersistence_location " << dir_.path.string() << "/\n"
       << "log_dest file " << (dir_.path / "mosquitto.log").string() << "\n"
       << "log_type all\nmax_queued_messages 100000\n";
  if (opts_.users.empty()) {
    conf << "allow_anonymous true\n";
  } else {
    conf << "allow_anonymous false\npassword_file " << (dir_.path / "passwd").string() << "\n";
    write_file(dir_.path / "passwd", "");
    for (const auto& [u, p] : opts_.users)
      sh("mosquitto_passwd -b " + (dir_.path / "passwd").string() + " " + u + " " + p);
  }
  if (opts_.tls) {
    conf << "cafile " << opts_.certs->ca.string() << "\ncertfile " << opts_.certs->server_cert.string()
         << "\nkeyfile " << opts_.certs->server_key.string() << "\n";
  }
  write_file(dir_.path / "mosquitto.conf", conf.str());
  start();
}

Broker::~Broker() {
  if (pid_ > 0) {
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
  }
}

void Broker::start() {
  if (pid_ > 0) throw std::logic_error("Broker::start: mosquitto is already running");
  pid_ = ::fork();
  if (pid_ == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // never outlive a crashed test
    const std::string conf = (dir_.path / "mosquitto.conf").string();
    ::execl("/usr/sbin/mosquitto", "mosquitto", "-c", conf.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  const bool up = eventually([&] {
    const int s = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port()));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    const bool ok = ::connect(s, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
    ::close(s);
    return ok;
  }, 10s);
  if (!up) throw std::runtime_error("mosquitto did not start:\n" + log());
  // Something accepting on the port is not proof that it is our mosquitto.
  if (::waitpid(pid_, nullptr, WNOHANG) != 0) {
    pid_ = -1;
    throw std::runtime_error("mosquitto exited at start:\n" + log());
  }
}

void Broker::stop() {
  if (pid_ <= 0) return;
  ::kill(pid_, SIGTERM);
  ::waitpid(pid_, nullptr, 0);
  pid_ = -1;
}

std::string Broker::url() const {
  return std::string(opts_.tls ? "mqtts" : "mqtt") + "://127.0.0.1:" + std::to_string(port());
}

std::string Broker::log() const {
  std::ifstream f(dir_.path / "mosquitto.log");
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

Client::Client(const std::string& url, ClientOptions o) {
  std::string paho_url = url;
  if (paho_url.rfind("mqtts://", 0) == 0) paho_url = "ssl://" + paho_url.substr(8);
  if (paho_url.rfind("mqtt://", 0) == 0) paho_url = "tcp://" + paho_url.substr(7);
  const bool persistent = !o.client_id.empty();
  if (!persistent) o.client_id = "test-" + std::to_string(std::random_device{}());
  cli_ = std::make_unique<mqtt::async_client>(paho_url, o.client_id);
  mqtt::connect_options co;
  co.set_clean_session(!persistent);
  co.set_automatic_reconnect(1, 2);
  if (!o.username.empty()) {
    co.set_user_name(o.username);
    co.set_password(o.password);
  }
  if (!o.ca_file.empty()) {
    mqtt::ssl_options so;
    so.set_trust_store(o.ca_file);
    co.set_ssl(so);
  }
  cli_->start_consuming();
  cli_->connect(co)->wait_for(10s);
  if (!cli_->is_connected()) throw std::runtime_error("test client cannot connect to " + url);
}

Client::~Client() {
  try {
    cli_->stop_consuming();
    if (cli_->is_connected()) cli_->disconnect()->wait_for(2s);
  } catch (const mqtt::exception&) {
    // The broker may be gone already.
  }
}

void Client::subscribe(const std::string& filter, int qos) { cli_->subscribe(filter, qos)->wait_for(5s); }

void Client::publish(const std::string& topic, const std::string& payload, int qos, bool retain) {
  cli_->publish(topic, payload.data(), payload.size(), qos, retain)->wait_for(5s);
}

std::optional<mqtt::const_message_ptr> Client::wait(const std::string& topic,
                                                    std::chrono::milliseconds timeout) {
  for (auto it = pending_.begin(); it != pending_.end(); ++it)
    if ((*it)->get_topic() == topic) {
      auto m = *it;
      pending_.erase(it);
      return m;
    }
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    mqtt::const_message_ptr m;
    if (!cli_->try_consume_message_for(&m, 100ms) || !m) continue;  // null: connection lost
    if (m->get_topic() == topic) return m;
    pending_.push_back(m);
  }
  return std::nullopt;
}

std::vector<std::string> Client::drain(const std::string& topic, std::chrono::milliseconds quiet) {
  std::vector<std::string> out;
  while (auto m = wait(topic, quiet)) out.push_back((*m)->to_string());
  return out;
}

std::map<std::string, std::string> Client::retained(std::chrono::milliseconds quiet) {
  std::map<std::string, std::string> out;
  for (const auto& m : pending_)
    if (m->is_retained()) out[m->get_topic()] = m->to_string();
  pending_.clear();
  mqtt::const_message_ptr m;
  while (cli_->try_consume_message_for(&m, quiet) && m)
    if (m->is_retained()) out[m->get_topic()] = m->to_string();
  return out;
}

IoThread::IoThread() : guard_(io.get_executor()), thread_([this] { io.run(); }) {}
IoThread::~IoThread() {
  guard_.reset();
  io.stop();
  thread_.join();
}

bool eventually(const std::function<bool()>& pred, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    if (pred()) return true;
    std::this_thread::sleep_for(50ms);
  }
  return pred();
}

}  // namespace hydro::telemetry::test

namespace hydro::telemetry::test {
TelemetryConfig parse_config(const nlohmann::json& root) {
  hydro::config::Issues issues;
  hydro::config::ObjectReader r(&root, "", issues);
  auto c = parse_telemetry_config(r.object("mqtt"), r.object("blynk"), issues);
  r.finish();
  if (!issues.ok()) throw std::runtime_error(issues.str());
  return c;
}
}  // namespace hydro::telemetry::test

#include <poll.h>
namespace hydro::telemetry::test {
Probe::Probe(const fs::path& config_file, const fs::path& state_dir) {
  int to_child[2], from_child[2];
  if (::pipe(to_child) != 0 || ::pipe(from_child) != 0) throw std::runtime_error("pipe failed");
  pid_ = ::fork();
  if (pid_ == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    ::dup2(to_child[0], 0);
    ::dup2(from_child[1], 1);
    ::close(to_child[1]);
    ::close(from_child[0]);
    ::execl(HYDRO_TELEMETRY_PROBE, "telemetry_probe", config_file.c_str(), state_dir.c_str(),
            static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::close(to_child[0]);
  ::close(from_child[1]);
  in_ = to_child[1];
  out_ = from_child[0];
}

Probe::~Probe() {
  if (pid_ > 0) kill9();
  ::close(in_);
  ::close(out_);
}

void Probe::send(const nlohmann::json& line) {
  const std::string s = line.dump() + "\n";
  if (::write(in_, s.data(), s.size()) != static_cast<ssize_t>(s.size()))
    throw std::runtime_error("write to probe failed");
}

std::optional<nlohmann::json> Probe::read(const std::string& key, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    for (auto nl = buf_.find('\n'); nl != std::string::npos; nl = buf_.find('\n')) {
      auto j = nlohmann::json::parse(buf_.substr(0, nl), nullptr, false);
      buf_.erase(0, nl + 1);
      if (j.is_object() && j.contains(key)) return j[key];
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return std::nullopt;
    pollfd p{out_, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) continue;
    char chunk[4096];
    const auto n = ::read(out_, chunk, sizeof chunk);
    if (n <= 0) return std::nullopt;
    buf_.append(chunk, static_cast<std::size_t>(n));
  }
}

nlohmann::json Probe::health() {
  send({{"health", true}});
  auto h = read("health");
  if (!h) throw std::runtime_error("probe did not answer a health request");
  return *h;
}

void Probe::kill9() {
  ::kill(pid_, SIGKILL);
  ::waitpid(pid_, nullptr, 0);
  pid_ = -1;
}
}  // namespace hydro::telemetry::test
