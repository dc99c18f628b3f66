// hydroctl backup and restore (docs/history.md, "Backup and restore").
// backup asks hydrod for the archive over the socket and hands it the file
// to write, opened here with the operator's rights; restore runs offline,
// with hydrod stopped, and checks the whole archive before it touches the
// state directory.
#include <fcntl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <optional>
#include <ostream>

#include "commands.hpp"
#include "hydro/history/backup.hpp"

namespace hydro::cli {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// What a state directory holds that a backup brings back (the SQLite files
// with their journals, so that no stale -wal is replayed over a restored
// database).
constexpr const char* kStateEntries[] = {"history.sqlite",           "history.sqlite-wal",
                                         "history.sqlite-shm",       "history.sqlite-journal",
                                         "alerts-outbox.sqlite",     "alerts-outbox.sqlite-wal",
                                         "alerts-outbox.sqlite-shm", "alerts-outbox.sqlite-journal",
                                         "mqtt-retained.json",       "mqtt"};

// 20261222T141900Z
std::string stamp(std::int64_t wall_ms) {
  const std::time_t t = static_cast<std::time_t>(wall_ms / 1000);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y%m%dT%H%M%SZ", &tm);
  return buf;
}

std::int64_t now_ms(const Context& ctx) {
  if (ctx.now_ms) return ctx.now_ms();
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string unit_name(const Context& ctx) {
  return ctx.instance.empty() ? "hydrod" : "hydrod@" + ctx.instance;
}

// The archives `backup DIR` names, oldest first.
std::vector<fs::path> archives_in(const fs::path& dir, const std::string& unit) {
  std::vector<fs::path> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const auto name = e.path().filename().string();
    if (e.is_regular_file(ec) && name.starts_with(unit + "-") && name.ends_with(".tar") &&
        name.size() == unit.size() + 1 + 16 + 4)  // unit-YYYYmmddTHHMMSSZ.tar
      out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

class OpenFile {
 public:
  explicit OpenFile(int fd) : fd_(fd) {}
  ~OpenFile() {
    if (fd_ >= 0) ::close(fd_);
  }
  OpenFile(const OpenFile&) = delete;
  OpenFile& operator=(const OpenFile&) = delete;
  [[nodiscard]] int get() const { return fd_; }

 private:
  int fd_;
};

void fsync_dir(const fs::path& dir) {
  const OpenFile d(::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (d.get() >= 0) ::fsync(d.get());
}

std::string mb(std::uint64_t bytes) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f MB", static_cast<double>(bytes) / 1e6);
  return buf;
}

}  // namespace

int cmd_backup(const Args& args, Context& ctx) {
  std::string target;
  int keep = 0;
  bool as_json = false;
  auto cli =
      command_parser("backup FILE|DIR [--keep N]",
                     "Asks hydrod for a consistent snapshot while it runs (dosing goes on): the\n"
                     "history with every saved state (calibration, learned response, profile,\n"
                     "pause, lockouts, bottles), the config file, and the MQTT and alert\n"
                     "outboxes, in one tar archive with a manifest (version, instance, time, a\n"
                     "SHA-256 per member). hydroctl opens FILE and hydrod writes into it; the\n"
                     "archive is then read back and checked before it gets its name.\n"
                     "Restore it with 'hydroctl restore'.");
  cli.positional("FILE|DIR",
                 "the archive to write (it must not exist), or a directory:\n"
                 "then DIR/hydrod[@NAME]-<UTC time>.tar",
                 target)
      .required();
  cli.value("--keep", "N", "with a DIR: keep the newest N of its archives, remove the rest",
            [&keep](const std::string& v) {
              const double n = parse_number(v, "--keep");
              if (!(n >= 1 && n <= 10000 && n == static_cast<int>(n)))
                throw UsageError("--keep must be a whole number 1..10000");
              keep = static_cast<int>(n);
            });
  cli.flag("--json", "hydrod's reply (the manifest's members) as is, with the file", as_json);
  if (!parse_args(cli, args, ctx)) return kOk;
  std::error_code ec;
  const bool into_dir = fs::is_directory(target, ec);
  if (keep > 0 && !into_dir) throw UsageError("--keep needs a directory to keep archives in");
  const fs::path file =
      into_dir ? fs::path(target) / (unit_name(ctx) + "-" + stamp(now_ms(ctx)) + ".tar")
               : fs::path(target);
  if (fs::exists(file, ec)) throw std::runtime_error(file.string() + " exists; not overwritten");
  const fs::path partial = file.string() + ".partial";
  json r;
  {
    const OpenFile out(::open(partial.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0640));
    if (out.get() < 0) throw std::runtime_error(partial.string() + ": " + std::strerror(errno));
    // A week of history is tens of MB: give it minutes unless --timeout said.
    if (ctx.timeout == std::chrono::milliseconds(10'000)) ctx.timeout = std::chrono::minutes(10);
    try {
      r = call(ctx, {{"cmd", "backup"}}, out.get());
    } catch (...) {
      fs::remove(partial, ec);
      throw;
    }
  }
  // Read back: what is on disk is what the manifest says, and each database
  // passes its integrity check.
  const fs::path scratch = partial.string() + ".check";
  try {
    backup::verify_archive(partial.string(), scratch.string());
  } catch (const backup::BackupError& e) {
    fs::remove_all(scratch, ec);
    fs::remove(partial, ec);
    throw std::runtime_error(std::string("the archive hydrod wrote does not check out, so it was removed: ") +
                             e.what());
  } catch (...) {
    fs::remove_all(scratch, ec);
    fs::remove(partial, ec);
    throw;
  }
  fs::remove_all(scratch, ec);
  fs::rename(partial, file);
  fsync_dir(file.parent_path().empty() ? fs::path(".") : file.parent_path());
  std::vector<std::string> removed;
  if (keep > 0) {
    const auto all = archives_in(target, unit_name(ctx));
    for (std::size_t i = 0; i + static_cast<std::size_t>(keep) < all.size(); ++i)
      if (fs::remove(all[i], ec)) removed.push_back(all[i].string());
  }
  r["file"] = file.string();
  r["file_bytes"] = fs::file_size(file, ec);
  r["removed"] = removed;
  if (print_json(r, as_json, ctx)) return kOk;
  ctx.out << "backup " << file.string() << ": " << field(r, "members").size() << " members, "
          << mb(r["file_bytes"].get<std::uint64_t>()) << ", "
          << (field(r, "instance").is_string() ? "hydrod@" + r["instance"].get<std::string>()
                                               : std::string("hydrod"))
          << " at " << show_time(field(r, "created")) << " (" << field(r, "duration_ms").dump()
          << " ms), checked\n";
  for (const auto& f : removed) ctx.out << "removed " << f << " (--keep " << keep << ")\n";
  return kOk;
}

namespace {

// hydrod holds SQLite's shared lock on the -shm file's "DMS" byte for as long
// as it has the database open (SQLite's unix VFS: byte 128); a stopped one
// holds none, whatever files it left.
std::optional<pid_t> in_use_by(const fs::path& db) {
  const auto shm = db.string() + "-shm";
  const OpenFile f(::open(shm.c_str(), O_RDONLY | O_CLOEXEC));
  if (f.get() < 0) return std::nullopt;
  struct flock l {};
  l.l_type = F_WRLCK;
  l.l_whence = SEEK_SET;
  l.l_start = 128;
  l.l_len = 1;
  if (::fcntl(f.get(), F_GETLK, &l) != 0 || l.l_type == F_UNLCK) return std::nullopt;
  return l.l_pid;
}

bool socket_answers(const std::string& path) {
  const OpenFile s(::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0));
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (s.get() < 0 || path.size() >= sizeof addr.sun_path) return false;
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  return ::connect(s.get(), reinterpret_cast<const sockaddr*>(&addr), sizeof addr) == 0;
}

// As the directory it goes into (restore as root for hydrod's own).
void own_like(const fs::path& p, const fs::path& like) {
  struct stat st {};
  if (::geteuid() != 0 || ::stat(like.c_str(), &st) != 0) return;
  std::error_code ec;
  if (::lchown(p.c_str(), st.st_uid, st.st_gid) != 0) return;
  if (fs::is_directory(p, ec))
    for (auto it = fs::recursive_directory_iterator(p, ec); !ec && it != fs::end(it);
         it.increment(ec))
      (void)::lchown(it->path().c_str(), st.st_uid, st.st_gid);
}

}  // namespace

int cmd_restore(const Args& args, Context& ctx) {
  std::string archive, state_dir, config_dest;
  bool as_json = false;
  auto cli =
      command_parser("restore FILE [-i NAME | --state-dir DIR] [--config FILE]",
                     "Puts a backup back, with hydrod stopped: into hydrod@NAME's state\n"
                     "(-i NAME: /var/lib/hydroctl/NAME and /etc/hydroctl/NAME.json), the plain\n"
                     "hydrod's (neither), or any directory (--state-dir: a new machine, a test).\n"
                     "Every member's SHA-256 and each database's PRAGMA integrity_check are\n"
                     "checked before anything is touched: a torn, truncated, damaged or\n"
                     "foreign archive is refused, naming the bad member, and nothing changes.\n"
                     "What it replaces is kept in DIR/replaced-<UTC time> (and the config as\n"
                     "FILE.replaced-<UTC time>): remove them once the restored hydrod runs.");
  cli.positional("FILE", "an archive made by 'hydroctl backup'", archive).required();
  cli.value("--state-dir", "DIR", "restore the state into DIR (created if missing)", state_dir);
  cli.value("--config", "FILE",
            "write the archive's config file here (default with -i NAME:\n"
            "/etc/hydroctl/NAME.json, without: /etc/hydroctl/hydroctl.json;\n"
            "with --state-dir: not written unless given)",
            config_dest);
  cli.flag("--json", "what was restored, as JSON", as_json);
  if (!parse_args(cli, args, ctx)) return kOk;
  if (!state_dir.empty() && ctx.instance_on_command_line)
    throw UsageError("give -i NAME or --state-dir DIR, not both");
  const bool own_dir = state_dir.empty();
  if (own_dir) {
    state_dir =
        ctx.instance.empty() ? std::string(instance::kStateDir) : instance::state_dir(ctx.instance);
    if (config_dest.empty())
      config_dest = (fs::path(ctx.config_dir) /
                     (ctx.instance.empty() ? "hydroctl.json" : ctx.instance + ".json"))
                        .string();
  }
  const fs::path dir = fs::absolute(state_dir).lexically_normal();
  const fs::path parent = dir.parent_path();
  std::error_code ec;
  if (!fs::is_directory(parent, ec))
    throw std::runtime_error(parent.string() + ": no such directory");
  const std::string when = stamp(now_ms(ctx));
  // Beside DIR, so that moving the restored files in is a rename.
  const fs::path staging =
      parent / ("." + dir.filename().string() + ".restore-" + std::to_string(::getpid()));
  struct Cleanup {
    fs::path p;
    ~Cleanup() {
      std::error_code e;
      fs::remove_all(p, e);
    }
  } cleanup{staging};
  fs::remove_all(staging, ec);
  fs::create_directories(staging);

  const auto v = backup::verify_archive(archive, (staging / "check").string());

  // hydrod must be stopped: its socket (for its own directory) and SQLite's
  // lock on each database say whether it runs.
  if (own_dir && socket_answers(ctx.socket_path))
    throw std::runtime_error(unit_name(ctx) + " is running (its socket " + ctx.socket_path +
                             " answers); stop it first: systemctl stop " + unit_name(ctx));
  for (const char* db : {"history.sqlite", "alerts-outbox.sqlite"})
    if (const auto pid = in_use_by(dir / db))
      throw std::runtime_error((dir / db).string() + " is open in process " + std::to_string(*pid) +
                               " (a running hydrod?); stop it first, nothing was changed");

  // Everything extracted beside DIR first: a full disk fails here, before
  // DIR changes.
  std::optional<fs::path> config_staged;
  for (const auto& m : v.manifest.members) {
    const fs::path to = staging / m.name;
    fs::create_directories(to.parent_path());
    backup::extract_member(v, m, to.string());
    if (m.name.starts_with("config/")) config_staged = to;
  }
  const bool created = !fs::exists(dir, ec);
  if (created) fs::create_directories(dir);
  std::optional<fs::path> aside;
  std::vector<std::string> moved, restored;
  try {
    for (const char* entry : kStateEntries) {
      if (!fs::exists(dir / entry, ec)) continue;
      if (!aside) {
        aside = dir / ("replaced-" + when);
        fs::create_directory(*aside);
      }
      fs::rename(dir / entry, *aside / entry);
      moved.emplace_back(entry);
    }
    for (const auto& e : fs::directory_iterator(staging / "state")) {
      fs::rename(e.path(), dir / e.path().filename());
      restored.push_back((dir / e.path().filename()).string());
      own_like(dir / e.path().filename(), dir);
    }
  } catch (const std::exception& e) {
    // Half swapped: the previous state goes back where it was.
    for (const auto& r : restored) fs::remove_all(r, ec);
    for (const auto& m : moved) fs::rename(*aside / m, dir / m, ec);
    if (aside) fs::remove(*aside, ec);
    throw std::runtime_error(std::string("restore failed while swapping the files in (") +
                             e.what() + "); the previous state was put back");
  }
  fsync_dir(dir);
  std::optional<std::string> config_aside;
  if (config_staged && !config_dest.empty()) {
    const fs::path dest(config_dest);
    const fs::path tmp = dest.string() + ".restoring";
    fs::copy_file(*config_staged, tmp, fs::copy_options::overwrite_existing);
    if (fs::exists(dest, ec)) {
      config_aside = dest.string() + ".replaced-" + when;
      struct stat st {};
      if (::stat(dest.c_str(), &st) == 0) {
        ::chmod(tmp.c_str(), st.st_mode & 07777);
        if (::geteuid() == 0) (void)::chown(tmp.c_str(), st.st_uid, st.st_gid);
      }
      fs::rename(dest, *config_aside);
    }
    fs::rename(tmp, dest);
    fsync_dir(dest.parent_path().empty() ? fs::path(".") : dest.parent_path());
  }

  json members = json::array();
  for (const auto& m : v.manifest.members) members.push_back(m.name);
  const json out = {{"archive", archive},
                    {"instance", v.manifest.instance.empty() ? json() : json(v.manifest.instance)},
                    {"created", v.manifest.created},
                    {"version", v.manifest.version},
                    {"state_dir", dir.string()},
                    {"restored", restored},
                    {"members", members},
                    {"replaced", aside ? json(aside->string()) : json()},
                    {"config", config_staged && !config_dest.empty() ? json(config_dest) : json()},
                    {"config_replaced", config_aside ? json(*config_aside) : json()}};
  if (print_json(out, as_json, ctx)) return kOk;
  ctx.out << "restored " << archive << " ("
          << (v.manifest.instance.empty() ? "hydrod" : "hydrod@" + v.manifest.instance) << " at "
          << show_time(v.manifest.created) << ", hydroctl " << v.manifest.version << ") into "
          << dir.string() << (created ? " (created)" : "") << "\n";
  ctx.out << "  checked: " << members.size() << " members' SHA-256, PRAGMA integrity_check\n";
  if (aside) ctx.out << "  the state it replaced is in " << aside->string() << "\n";
  if (config_staged && !config_dest.empty())
    ctx.out << "  config: " << config_dest
            << (config_aside ? " (the one it replaced: " + *config_aside + ")" : "") << "\n";
  else if (config_staged)
    ctx.out << "  config: not written (give --config FILE); it is "
            << config_staged->filename().string() << " in the archive\n";
  if (aside || config_aside)
    ctx.out << "Start hydrod, check 'hydroctl status', then remove what was replaced.\n";
  return kOk;
}

}  // namespace hydro::cli
