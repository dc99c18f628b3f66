#pragma once
// The backup archive of one hydrod (docs/history.md, "Backup and restore"):
// a POSIX tar (ustar) file that `tar tf` lists, holding
//   state/history.sqlite       the history and every saved state (core,
//                              calibration, profile, MQTT hand-over seq)
//   state/alerts-outbox.sqlite the alerts not yet delivered (when present)
//   state/mqtt-retained.json   the retained topics hydrod owns (when present)
//   state/mqtt/...             Paho's offline buffer (when present)
//   config/NAME.json           the config file hydrod runs with
//   manifest.json              format, version, instance, time, and each
//                              member's size and SHA-256
//   manifest.json.sha256       the SHA-256 of manifest.json
// hydrod writes it (write_backup, on a thread of its own: SQLite's online
// backup API copies each database inside one read transaction, which in WAL
// mode never blocks the writer), hydroctl checks it (verify_archive) before
// `restore` touches anything. Only sqlite3, OpenSSL's SHA-256 and JSON: no
// daemon code, so hydroctl links it.
#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace hydro::backup {

inline constexpr const char* kFormat = "hydroctl-backup";
inline constexpr int kFormatVersion = 1;
inline constexpr const char* kManifest = "manifest.json";
inline constexpr const char* kManifestSum = "manifest.json.sha256";
inline constexpr const char* kHistoryMember = "state/history.sqlite";

// Names the member (or the file) that is wrong.
class BackupError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Member {
  std::string name;  // "state/history.sqlite"
  std::uint64_t size = 0;
  std::string sha256;  // lower-case hex
};

struct Manifest {
  std::string version;   // hydrod's version::text()
  std::string instance;  // hydrod@NAME's NAME; empty for the plain hydrod
  std::string created;   // ISO-8601 UTC
  std::int64_t created_ms = 0;
  std::string config_file;  // where it came from
  std::vector<Member> members;
};

// What hydrod backs up.
struct Sources {
  std::string state_dir;
  std::string history_db;   // hydrod's history file (history.db_file)
  std::string config_file;  // may be empty (no config file)
  std::string instance;
  std::string version;
};

// Writes the archive to `fd` (not closed) and fsyncs it. `scratch_dir`
// receives the database snapshots for as long as they are copied into the
// archive. Throws BackupError naming what could not be read or written.
Manifest write_backup(int fd, const Sources& sources, const std::string& scratch_dir,
                      std::int64_t now_ms);

// An archive checked through: every tar header, every member against the
// manifest's size and SHA-256, no member missing, extra or outside state/ and
// config/, and each .sqlite member's `PRAGMA integrity_check`, run on a copy
// extracted into `scratch_dir`. Throws BackupError listing every problem,
// each naming its member; a file that is not such an archive at all says so.
struct Verified {
  std::string path;
  Manifest manifest;
  std::map<std::string, std::uint64_t> offsets;  // member -> its data's offset
};
Verified verify_archive(const std::string& path, const std::string& scratch_dir);

// Copies a verified member into `dest` (created, fsynced).
void extract_member(const Verified& archive, const Member& member, const std::string& dest);

// The lower-case hex SHA-256 of a file's bytes.
std::string sha256_file(const std::string& path);
// "ok", or SQLite's first complaints; throws BackupError when the file cannot
// be opened as a database at all.
std::string integrity_check(const std::string& sqlite_file);

}  // namespace hydro::backup
