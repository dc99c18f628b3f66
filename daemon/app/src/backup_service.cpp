#include "backup_service.hpp"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>

namespace hydro::app {

using nlohmann::json;

namespace {

// As history::QueryWorker's: Linux keeps a nice value per thread.
void lower_priority() {
  const auto tid = static_cast<id_t>(::syscall(SYS_gettid));
  const int base = ::getpriority(PRIO_PROCESS, tid);
  ::setpriority(PRIO_PROCESS, tid, std::min(19, base + 10));
}

}  // namespace

BackupService::BackupService(Post post, backup::Sources sources, std::string scratch_dir)
    : post_(std::move(post)), sources_(std::move(sources)), scratch_dir_(std::move(scratch_dir)) {}

BackupService::~BackupService() {
  if (thread_.joinable()) thread_.join();
}

bool BackupService::start(ControlServer::Passed file, std::int64_t now_ms, Done done) {
  if (*running_) return false;
  if (thread_.joinable()) thread_.join();  // the last one, finished
  *running_ = true;
  thread_ = std::thread([this, file = std::move(file), now_ms, done = std::move(done),
                         running = std::weak_ptr<bool>(running_)]() mutable {
    lower_priority();
    const auto t0 = std::chrono::steady_clock::now();
    json result;
    std::string error;
    try {
      const auto m = backup::write_backup(file->get(), sources_, scratch_dir_, now_ms);
      json members = json::array();
      std::uint64_t bytes = 0;
      for (const auto& e : m.members) {
        members.push_back({{"name", e.name}, {"size", e.size}, {"sha256", e.sha256}});
        bytes += e.size;
      }
      result = {{"created", m.created},
                {"created_ms", m.created_ms},
                {"instance", m.instance.empty() ? json() : json(m.instance)},
                {"version", m.version},
                {"members", members},
                {"member_bytes", bytes},
                {"duration_ms", std::chrono::duration_cast<std::chrono::milliseconds>(
                                    std::chrono::steady_clock::now() - t0)
                                    .count()}};
      spdlog::info("backup: {} members, {} bytes, in {} ms", m.members.size(), bytes,
                   result["duration_ms"].get<std::int64_t>());
    } catch (const std::exception& e) {
      error = std::string("backup failed: ") + e.what();
      spdlog::error("{}", error);
    }
    file.reset();  // closed before the reply: the client's file is complete
    post_([running, done = std::move(done), result = std::move(result),
           error = std::move(error)]() mutable {
      if (auto r = running.lock()) *r = false;
      done(std::move(result), std::move(error));
    });
  });
  return true;
}

}  // namespace hydro::app
