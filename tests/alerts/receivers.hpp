#pragma once
// Real receivers for the alerts tests, on loopback: Python's http.server
// (http_receiver.py) and aiosmtpd (smtp_receiver.py), started as processes.
// HYDRO_PYTHON3 and HYDRO_ALERTS_TESTS (this directory) come from CMake.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace hydro::alerts::test {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

inline std::int64_t now_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

inline std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline std::vector<nlohmann::json> lines(const fs::path& p) {
  std::vector<nlohmann::json> out;
  std::ifstream in(p);
  for (std::string l; std::getline(in, l);)
    if (!l.empty()) out.push_back(nlohmann::json::parse(l));
  return out;
}

template <class Pred>
inline bool eventually(Pred pred, std::chrono::milliseconds limit = 10s) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(20ms);
  }
  return pred();
}

class Process {
 public:
  explicit Process(std::vector<std::string> argv) {
    std::vector<char*> args;
    for (auto& a : argv) args.push_back(a.data());
    args.push_back(nullptr);
    if (posix_spawn(&pid_, args[0], nullptr, nullptr, args.data(), environ) != 0) pid_ = -1;
  }
  ~Process() { stop(); }
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;
  void stop() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGTERM);
    int st = 0;
    ::waitpid(pid_, &st, 0);
    pid_ = -1;
  }

 private:
  pid_t pid_ = -1;
};

class Dir {
 public:
  Dir() {
    char tmpl[] = "/tmp/hydro-alerts-XXXXXX";
    path_ = ::mkdtemp(tmpl);
  }
  ~Dir() { fs::remove_all(path_); }
  [[nodiscard]] fs::path operator/(const std::string& name) const { return path_ / name; }

 private:
  fs::path path_;
};

// An HTTP receiver; its answer is set with mode("500"), mode("hang"), ...
class HttpReceiver {
 public:
  HttpReceiver(const Dir& dir, int port = 0) : dir_(dir) { start(port); }
  void start(int port) {
    fs::remove(dir_ / "http.port");
    proc_ = std::make_unique<Process>(std::vector<std::string>{
        HYDRO_PYTHON3, HYDRO_ALERTS_TESTS "/http_receiver.py", (dir_ / "http.port").string(),
        (dir_ / "http.log").string(), (dir_ / "http.mode").string(), std::to_string(port)});
    EXPECT_TRUE(eventually([&] { return fs::exists(dir_ / "http.port"); }));
    port_ = std::stoi(slurp(dir_ / "http.port"));
  }
  void stop() { proc_.reset(); }
  void mode(const std::string& m) const { std::ofstream(dir_ / "http.mode") << m; }
  [[nodiscard]] std::string url(const std::string& path = "") const {
    return "http://127.0.0.1:" + std::to_string(port_) + path;
  }
  [[nodiscard]] int port() const { return port_; }
  [[nodiscard]] std::vector<nlohmann::json> requests() const { return lines(dir_ / "http.log"); }
  [[nodiscard]] std::size_t answered(int status) const {
    std::size_t n = 0;
    for (const auto& r : requests()) n += r["status"] == status;
    return n;
  }

 private:
  const Dir& dir_;
  std::unique_ptr<Process> proc_;
  int port_ = 0;
};

}  // namespace hydro::alerts::test
