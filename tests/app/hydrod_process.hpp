#pragma once
// Test helper: a real hydrod process with its own temp dir, config file, state
// directory and control socket, talking to a real mega-sim through a symlink
// the test can re-point (a "re-plugged" Mega appears at the same path).
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "socket_client.hpp"

namespace hydro::apptest {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

inline std::string make_temp_dir(const char* prefix) {
  std::string tmpl = (fs::temp_directory_path() / (std::string(prefix) + "-XXXXXX")).string();
  if (::mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
  return tmpl;
}

inline std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class HydrodProcess {
 public:
  // `patch` is merged (RFC 7386) over a fast test config whose paths all lie in `dir`;
  // `args` follow --config FILE on hydrod's command line.
  HydrodProcess(std::string dir, const json& patch, std::vector<std::string> args = {})
      : dir_(std::move(dir)), args_(std::move(args)) {
    config_ = {
        {"state_dir", dir_ + "/state"},
        {"socket", {{"path", socket_path()}, {"mode", "0600"}}},
        {"log", {{"level", "debug"}}},
        {"sampling", {{"interval_s", 0.5}, {"read_samples", 5}}},
        {"serial", {{"port", port_path()}}},
        // mega-sim mixes in seconds: doses move the probes faster than a
        // real reservoir, past the shipped spike limits.
        {"sensors", {{"ph", {{"spike_ph", 2.5}}}, {"tds", {{"spike_ppm", 1500}}}}},
        {"control", {{"mix_s", 8}, {"recheck_s", 8}, {"settle_samples", 4}}},
        {"level", {{"mix_after_fill_s", 5}}},
        {"history", {{"flush_interval_s", 2}}},
    };
    config_.merge_patch(patch);
    write_config(config_.dump(2));
    start();
  }
  ~HydrodProcess() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  HydrodProcess(const HydrodProcess&) = delete;
  HydrodProcess& operator=(const HydrodProcess&) = delete;

  [[nodiscard]] std::string socket_path() const { return dir_ + "/hydrod.sock"; }
  [[nodiscard]] std::string port_path() const { return dir_ + "/ttyMEGA"; }
  [[nodiscard]] std::string config_path() const { return dir_ + "/hydrod.json"; }
  [[nodiscard]] std::string db_path() const { return dir_ + "/state/history.sqlite"; }
  [[nodiscard]] const json& config() const { return config_; }
  [[nodiscard]] std::string log() const { return read_file(dir_ + "/hydrod.log"); }
  [[nodiscard]] pid_t pid() const { return pid_; }

  void write_config(const std::string& text) const { std::ofstream(config_path()) << text; }

  void start() {
    pid_ = ::fork();
    if (pid_ == 0) {
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);
      const int fd = ::open((dir_ + "/hydrod.log").c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      ::dup2(fd, 1);
      ::dup2(fd, 2);
      const std::string cfg = config_path();
      std::vector<const char*> argv = {HYDRO_HYDROD, "--config", cfg.c_str()};
      for (const auto& a : args_) argv.push_back(a.c_str());
      argv.push_back(nullptr);
      ::execv(HYDRO_HYDROD, const_cast<char* const*>(argv.data()));
      ::_exit(127);
    }
    const auto deadline = std::chrono::steady_clock::now() + 20s;
    while (std::chrono::steady_clock::now() < deadline) {
      if (!running()) throw std::runtime_error("hydrod exited at start:\n" + log());
      if (auto r = try_request({{"cmd", "status"}}); r && (*r)["ok"] == true) return;
      std::this_thread::sleep_for(100ms);
    }
    throw std::runtime_error("hydrod did not come up:\n" + log());
  }

  bool running() {
    if (pid_ <= 0) return false;
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == pid_) {
      exit_status_ = status;
      pid_ = -1;
      return false;
    }
    return true;
  }

  // SIGTERM and wait; the exit code (or 128+signal).
  int stop(std::chrono::seconds timeout = 15s) {
    if (!running()) return code(exit_status_);
    ::kill(pid_, SIGTERM);
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (running() && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(20ms);
    if (running()) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, &exit_status_, 0);
      pid_ = -1;
      return -1;
    }
    return code(exit_status_);
  }
  void signal(int sig) const { ::kill(pid_, sig); }

  std::optional<json> try_request(const json& request) const {
    Client c(socket_path());
    if (!c.connected() || !c.send(request.dump() + "\n")) return std::nullopt;
    return c.reply(10000);
  }
  json request(const json& request) const {
    auto r = try_request(request);
    if (!r) throw std::runtime_error("no reply from hydrod to " + request.dump());
    return *r;
  }
  json status() const {
    auto r = request({{"cmd", "status"}});
    if (r["ok"] != true) throw std::runtime_error("status failed: " + r.dump());
    return r["result"];
  }
  // Polls status every `every` until `done` holds; false after `timeout`.
  bool wait_for(const std::function<bool(const json&)>& done, std::chrono::seconds timeout,
                json* last = nullptr, std::chrono::milliseconds every = 250ms) const {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    json s;
    while (std::chrono::steady_clock::now() < deadline) {
      if (auto r = try_request({{"cmd", "status"}}); r && (*r)["ok"] == true) {
        s = (*r)["result"];
        if (done(s)) {
          if (last) *last = s;
          return true;
        }
      }
      std::this_thread::sleep_for(every);
    }
    if (last) *last = s;
    return false;
  }

 private:
  static int code(int status) {
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
  std::string dir_;
  std::vector<std::string> args_;
  json config_;
  pid_t pid_ = -1;
  int exit_status_ = 0;
};

}  // namespace hydro::apptest
