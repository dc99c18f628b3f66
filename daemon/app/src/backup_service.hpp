#pragma once
// `backup` on the control socket (docs/history.md, "Backup and restore"):
// the archive is written on a thread of its own, 10 nicer than the loop,
// so the loop (dosing, the serial link, the socket) never waits on it.
// The databases are copied by SQLite's online backup API inside one read
// transaction each, which in WAL mode never blocks hydrod's writer: doses go
// on being recorded and sent meanwhile. One backup at a time.
#include <nlohmann/json.hpp>

#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "hydro/app/control_server.hpp"
#include "hydro/history/backup.hpp"

namespace hydro::app {

class BackupService {
 public:
  using Post = std::function<void(std::function<void()>)>;
  // On the loop: the result, or an empty result and why it failed.
  using Done = std::function<void(nlohmann::json result, std::string error)>;

  BackupService(Post post, backup::Sources sources, std::string scratch_dir);
  // Waits for a backup in progress (the file it writes is the operator's).
  ~BackupService();
  BackupService(const BackupService&) = delete;
  BackupService& operator=(const BackupService&) = delete;

  // False when a backup is already running (`done` is not called then).
  bool start(ControlServer::Passed file, std::int64_t now_ms, Done done);
  [[nodiscard]] bool running() const { return *running_; }

 private:
  Post post_;
  backup::Sources sources_;
  std::string scratch_dir_;
  std::thread thread_;
  // Set on the loop; cleared on the loop when the result arrives.
  std::shared_ptr<bool> running_ = std::make_shared<bool>(false);
};

}  // namespace hydro::app
