#include "hydro/history/backup.hpp"

#include <fcntl.h>
#include <openssl/evp.h>
#include <sqlite3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <memory>
#include <optional>
#include <set>
#include <thread>

#include "hydro/common/json_text.hpp"
#include "hydro/common/time_text.hpp"
#include "hydro/history/read.hpp"
#include "sqlite.hpp"

namespace hydro::backup {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr std::size_t kBlock = 512;
constexpr std::size_t kChunk = 1 << 16;

std::string errno_text() { return std::strerror(errno); }

class Sha256 {
 public:
  Sha256() : ctx_(EVP_MD_CTX_new(), EVP_MD_CTX_free) {
    if (!ctx_ || EVP_DigestInit_ex(ctx_.get(), EVP_sha256(), nullptr) != 1)
      throw BackupError("SHA-256: OpenSSL cannot start a digest");
  }
  void add(const char* data, std::size_t n) { EVP_DigestUpdate(ctx_.get(), data, n); }
  std::string hex() {
    std::array<unsigned char, EVP_MAX_MD_SIZE> md{};
    unsigned int n = 0;
    EVP_DigestFinal_ex(ctx_.get(), md.data(), &n);
    static constexpr char kHex[] = "0123456789abcdef";
    std::string out;
    for (unsigned int i = 0; i < n; ++i) {
      out += kHex[md[i] >> 4];
      out += kHex[md[i] & 15];
    }
    return out;
  }

 private:
  std::unique_ptr<EVP_MD_CTX, void (*)(EVP_MD_CTX*)> ctx_;
};

class File {
 public:
  File(const std::string& path, int flags, mode_t mode = 0640)
      : path_(path), fd_(::open(path.c_str(), flags | O_CLOEXEC, mode)) {
    if (fd_ < 0) throw BackupError(path + ": " + errno_text());
  }
  ~File() { ::close(fd_); }
  File(const File&) = delete;
  File& operator=(const File&) = delete;
  [[nodiscard]] int fd() const { return fd_; }
  // Up to n bytes; fewer only at the end of the file.
  std::size_t read(char* buf, std::size_t n) {
    std::size_t got = 0;
    while (got < n) {
      const ssize_t r = ::read(fd_, buf + got, n - got);
      if (r < 0 && errno == EINTR) continue;
      if (r < 0) throw BackupError(path_ + ": " + errno_text());
      if (r == 0) break;
      got += static_cast<std::size_t>(r);
    }
    return got;
  }

 private:
  std::string path_;
  int fd_;
};

void write_all(int fd, const char* data, std::size_t n, const std::string& what) {
  while (n > 0) {
    const ssize_t w = ::write(fd, data, n);
    if (w < 0 && errno == EINTR) continue;
    if (w < 0) throw BackupError("writing the archive (" + what + "): " + errno_text());
    data += w;
    n -= static_cast<std::size_t>(w);
  }
}

// ---- tar (POSIX ustar) ----

void put_octal(char* field, std::size_t width, std::uint64_t v) {
  // width-1 digits and a NUL, as GNU tar writes them.
  for (std::size_t i = width - 1; i-- > 0; v >>= 3) field[i] = static_cast<char>('0' + (v & 7));
  field[width - 1] = '\0';
}

std::array<char, kBlock> tar_header(const std::string& name, std::uint64_t size,
                                    std::int64_t mtime_s) {
  std::array<char, kBlock> h{};
  // Names past 100 bytes go in the prefix field, split at a '/'.
  std::string prefix, base = name;
  if (name.size() > 100) {
    const auto cut = name.rfind('/', 155);
    if (cut == std::string::npos || name.size() - cut - 1 > 100)
      throw BackupError(name + ": name too long for the archive");
    prefix = name.substr(0, cut);
    base = name.substr(cut + 1);
  }
  std::memcpy(h.data(), base.data(), base.size());
  put_octal(&h[100], 8, 0640);
  put_octal(&h[108], 8, 0);
  put_octal(&h[116], 8, 0);
  put_octal(&h[124], 12, size);
  put_octal(&h[136], 12, static_cast<std::uint64_t>(std::max<std::int64_t>(mtime_s, 0)));
  h[156] = '0';
  std::memcpy(&h[257], "ustar", 6);
  std::memcpy(&h[263], "00", 2);
  std::memcpy(&h[345], prefix.data(), prefix.size());
  std::memset(&h[148], ' ', 8);
  unsigned sum = 0;
  for (const char c : h) sum += static_cast<unsigned char>(c);
  put_octal(&h[148], 7, sum);
  h[155] = ' ';
  return h;
}

class TarWriter {
 public:
  TarWriter(int fd, std::int64_t mtime_s) : fd_(fd), mtime_s_(mtime_s) {}

  Member add_text(const std::string& name, const std::string& text) {
    auto h = tar_header(name, text.size(), mtime_s_);
    write_all(fd_, h.data(), h.size(), name);
    write_all(fd_, text.data(), text.size(), name);
    pad(text.size(), name);
    Sha256 sum;
    sum.add(text.data(), text.size());
    return {name, text.size(), sum.hex()};
  }

  // Streams the file, hashing what it writes (one pass over the bytes).
  Member add_file(const std::string& name, const std::string& path) {
    File in(path, O_RDONLY);
    struct stat st {};
    if (::fstat(in.fd(), &st) != 0) throw BackupError(path + ": " + errno_text());
    const auto size = static_cast<std::uint64_t>(st.st_size);
    auto h = tar_header(name, size, mtime_s_);
    write_all(fd_, h.data(), h.size(), name);
    Sha256 sum;
    std::vector<char> buf(kChunk);
    std::uint64_t left = size;
    while (left > 0) {
      const auto n = in.read(buf.data(), std::min<std::uint64_t>(left, buf.size()));
      if (n == 0) throw BackupError(path + ": shrank while it was copied");
      sum.add(buf.data(), n);
      write_all(fd_, buf.data(), n, name);
      left -= n;
    }
    pad(size, name);
    return {name, size, sum.hex()};
  }

  void finish() {
    const std::array<char, 2 * kBlock> end{};
    write_all(fd_, end.data(), end.size(), "end of archive");
  }

 private:
  void pad(std::uint64_t size, const std::string& name) {
    static const std::array<char, kBlock> zeros{};
    if (const auto rest = size % kBlock; rest != 0)
      write_all(fd_, zeros.data(), kBlock - rest, name);
  }
  int fd_;
  std::int64_t mtime_s_;
};

struct TarEntry {
  std::string name;
  std::uint64_t offset = 0, size = 0;
};

std::optional<std::uint64_t> parse_octal(const char* field, std::size_t width) {
  std::uint64_t v = 0;
  bool digits = false;
  for (std::size_t i = 0; i < width; ++i) {
    const char c = field[i];
    if (c == '\0' || c == ' ') {
      if (digits) break;
      continue;
    }
    if (c < '0' || c > '7') return std::nullopt;
    v = v * 8 + static_cast<std::uint64_t>(c - '0');
    digits = true;
  }
  if (!digits) return std::nullopt;
  return v;
}

std::string field_text(const char* field, std::size_t width) {
  return {field, strnlen(field, width)};
}

// Every entry's header checked and its data within the file; the archive's
// end marker present. `path` names the archive in the errors.
std::vector<TarEntry> read_tar(File& in, std::uint64_t file_size) {
  std::vector<TarEntry> out;
  std::array<char, kBlock> h{};
  std::uint64_t at = 0;
  for (;;) {
    const std::string after = out.empty() ? "at the start" : "after member " + out.back().name;
    if (::lseek(in.fd(), static_cast<off_t>(at), SEEK_SET) < 0) throw BackupError(errno_text());
    const auto n = in.read(h.data(), kBlock);
    if (n < kBlock && out.empty())
      throw BackupError("not a hydroctl backup (not a tar archive: " + std::to_string(file_size) +
                        " bytes)");
    if (n < kBlock)
      throw BackupError("the archive is truncated " + after + " (no end-of-archive marker)");
    if (std::all_of(h.begin(), h.end(), [](char c) { return c == 0; })) return out;
    const auto stored = parse_octal(&h[148], 8);
    unsigned sum = 0;
    for (std::size_t i = 0; i < kBlock; ++i)
      sum += (i >= 148 && i < 156) ? 32u : static_cast<unsigned char>(h[i]);
    if (!stored || *stored != sum)
      throw BackupError(
          std::string(out.empty() ? "not a hydroctl backup (not a tar archive: " : "damaged: ") +
          "the tar header " + after + " fails its checksum" + (out.empty() ? ")" : ""));
    const std::string prefix = field_text(&h[345], 155);
    TarEntry e;
    e.name = (prefix.empty() ? "" : prefix + "/") + field_text(h.data(), 100);
    const auto size = parse_octal(&h[124], 12);
    if (!size) throw BackupError("member " + e.name + " has no valid size");
    e.size = *size;
    e.offset = at + kBlock;
    const char type = h[156];
    if (type != '0' && type != '\0')
      throw BackupError("member " + e.name + " is not a regular file (tar type '" +
                        std::string(1, type) + "')");
    if (e.offset + e.size > file_size)
      throw BackupError("member " + e.name + " is truncated: " +
                        std::to_string(file_size > e.offset ? file_size - e.offset : 0) +
                        " of its " + std::to_string(e.size) + " bytes are in the file");
    at = e.offset + (e.size + kBlock - 1) / kBlock * kBlock;
    out.push_back(std::move(e));
  }
}

std::string sha256_range(File& in, std::uint64_t offset, std::uint64_t size, int out_fd = -1,
                         const std::string& what = {}) {
  if (::lseek(in.fd(), static_cast<off_t>(offset), SEEK_SET) < 0) throw BackupError(errno_text());
  Sha256 sum;
  std::vector<char> buf(kChunk);
  while (size > 0) {
    const auto n = in.read(buf.data(), std::min<std::uint64_t>(size, buf.size()));
    if (n == 0) throw BackupError(what + ": ends early");
    sum.add(buf.data(), n);
    if (out_fd >= 0) write_all(out_fd, buf.data(), n, what);
    size -= n;
  }
  return sum.hex();
}

// Relative, below state/ or config/, no "." or ".." step: nothing a
// restore could write outside the directories it means.
bool safe_name(const std::string& name) {
  if (!(name.starts_with("state/") || name.starts_with("config/"))) return false;
  std::size_t start = 0;
  while (start <= name.size()) {
    const auto end = std::min(name.find('/', start), name.size());
    const auto part = name.substr(start, end - start);
    if (part.empty() || part == "." || part == "..") return false;
    start = end + 1;
  }
  return true;
}

// ---- SQLite ----

// A consistent copy of a live WAL database in one read transaction (the
// writer goes on meanwhile; pages are copied, nothing is rebuilt), then
// made a plain rollback-journal file, complete without a -wal beside it.
void snapshot_db(const std::string& from, const std::string& to) {
  history::sql::Db src(from, history::sql::Db::Mode::read_only);
  fs::remove(to);
  {
    history::sql::Db dst(to, history::sql::Db::Mode::write);
    sqlite3_backup* b = sqlite3_backup_init(dst.handle(), "main", src.handle(), "main");
    if (b == nullptr)
      throw BackupError(from + ": cannot start the backup: " + sqlite3_errmsg(dst.handle()));
    int rc = SQLITE_OK;
    for (int tries = 0;; ++tries) {
      rc = sqlite3_backup_step(b, -1);
      if ((rc != SQLITE_BUSY && rc != SQLITE_LOCKED) || tries == 100) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    sqlite3_backup_finish(b);
    if (rc != SQLITE_DONE) throw BackupError(from + ": backup failed: " + sqlite3_errstr(rc));
    dst.exec("PRAGMA journal_mode=DELETE");
  }
}

std::string manifest_text(const Manifest& m) {
  json members = json::array();
  for (const auto& e : m.members)
    members.push_back({{"name", e.name}, {"size", e.size}, {"sha256", e.sha256}});
  return json_text::dump(json{{"format", kFormat},
                              {"format_version", kFormatVersion},
                              {"version", m.version},
                              {"instance", m.instance.empty() ? json() : json(m.instance)},
                              {"created", m.created},
                              {"created_ms", m.created_ms},
                              {"config_file", m.config_file},
                              {"members", members}},
                         2) +
         "\n";
}

Manifest parse_manifest(const std::string& text) {
  const auto parsed = json_text::parse(text);
  const json& j = parsed.value;
  const auto foreign = [&](const std::string& why) {
    return BackupError(std::string("not a hydroctl backup (") + kManifest + ": " + why + ")");
  };
  if (!parsed.ok() || !j.is_object()) throw foreign("not a JSON object");
  if (j.value("format", json()) != kFormat)
    throw foreign("format is not \"" + std::string(kFormat) + "\"");
  const auto v = j.value("format_version", json());
  if (!v.is_number_integer() || v.get<int>() < 1) throw foreign("no format_version");
  if (v.get<int>() > kFormatVersion)
    throw BackupError("archive format " + std::to_string(v.get<int>()) +
                      " is newer than this hydroctl reads (" + std::to_string(kFormatVersion) +
                      ")");
  Manifest m;
  try {
    m.version = j.at("version").get<std::string>();
    m.instance = j.value("instance", json()).is_string() ? j["instance"].get<std::string>() : "";
    m.created = j.at("created").get<std::string>();
    m.created_ms = j.at("created_ms").get<std::int64_t>();
    m.config_file = j.value("config_file", "");
    for (const auto& e : j.at("members"))
      m.members.push_back({e.at("name").get<std::string>(), e.at("size").get<std::uint64_t>(),
                           e.at("sha256").get<std::string>()});
  } catch (const json::exception& e) {
    throw foreign(e.what());
  }
  return m;
}

void fsync_fd(int fd, const std::string& what) {
  if (::fsync(fd) != 0 && errno != EINVAL && errno != EROFS)
    throw BackupError(what + ": fsync: " + errno_text());
}

}  // namespace

std::string sha256_file(const std::string& path) {
  File in(path, O_RDONLY);
  struct stat st {};
  if (::fstat(in.fd(), &st) != 0) throw BackupError(path + ": " + errno_text());
  return sha256_range(in, 0, static_cast<std::uint64_t>(st.st_size), -1, path);
}

std::string integrity_check(const std::string& sqlite_file) {
  try {
    history::sql::Db db(sqlite_file, history::sql::Db::Mode::immutable);
    history::sql::Stmt check(db, "PRAGMA integrity_check(5)");
    std::string out;
    while (check.step()) out += (out.empty() ? "" : "; ") + check.text(0);
    return out;
  } catch (const std::exception& e) {
    throw BackupError(e.what());
  }
}

Manifest write_backup(int fd, const Sources& s, const std::string& scratch_dir,
                      std::int64_t now_ms) {
  Manifest m;
  m.version = s.version;
  m.instance = s.instance;
  m.created_ms = now_ms;
  m.created = time_text::iso8601_utc(now_ms);
  m.config_file = s.config_file;
  TarWriter tar(fd, now_ms / 1000);
  std::error_code ec;
  fs::create_directories(scratch_dir, ec);
  const auto snapshot = [&](const std::string& name, const std::string& db) {
    const auto copy =
        (fs::path(scratch_dir) / (fs::path(db).filename().string() + ".backup")).string();
    try {
      snapshot_db(db, copy);
      m.members.push_back(tar.add_file(name, copy));
    } catch (...) {
      fs::remove(copy, ec);
      throw;
    }
    fs::remove(copy, ec);
  };
  try {
    snapshot(kHistoryMember, s.history_db);
    const auto outbox = fs::path(s.state_dir) / "alerts-outbox.sqlite";
    if (fs::exists(outbox, ec)) snapshot("state/alerts-outbox.sqlite", outbox.string());
    const auto retained = fs::path(s.state_dir) / "mqtt-retained.json";
    if (fs::is_regular_file(retained, ec))
      m.members.push_back(tar.add_file("state/mqtt-retained.json", retained));
    // Paho's offline buffer: small files it writes whole.
    const auto mqtt = fs::path(s.state_dir) / "mqtt";
    if (fs::is_directory(mqtt, ec)) {
      std::vector<fs::path> files;
      for (auto it = fs::recursive_directory_iterator(mqtt, ec); !ec && it != fs::end(it);
           it.increment(ec))
        if (it->is_regular_file(ec)) files.push_back(it->path());
      std::sort(files.begin(), files.end());
      for (const auto& f : files) {
        try {
          m.members.push_back(tar.add_file("state/" + fs::relative(f, s.state_dir).string(), f));
        } catch (const BackupError&) {
          // Delivered and removed by Paho while we listed it: not pending any more.
          if (fs::exists(f, ec)) throw;
        }
      }
    }
    if (!s.config_file.empty())
      m.members.push_back(
          tar.add_file("config/" + fs::path(s.config_file).filename().string(), s.config_file));
  } catch (const history::HistoryError& e) {
    throw BackupError(e.what());
  }
  const auto text = manifest_text(m);
  tar.add_text(kManifest, text);
  Sha256 sum;
  sum.add(text.data(), text.size());
  tar.add_text(kManifestSum, sum.hex() + "\n");
  tar.finish();
  fsync_fd(fd, "the archive");
  fs::remove(scratch_dir, ec);  // when empty
  return m;
}

namespace {

Verified check_archive(File& in, const std::string& path, const std::string& scratch_dir) {
  struct stat st {};
  if (::fstat(in.fd(), &st) != 0) throw BackupError(errno_text());
  if (!S_ISREG(st.st_mode)) throw BackupError("not a regular file");
  const auto entries = read_tar(in, static_cast<std::uint64_t>(st.st_size));
  std::map<std::string, TarEntry> by_name;
  for (const auto& e : entries)
    if (!by_name.emplace(e.name, e).second)
      throw BackupError("member " + e.name + " appears twice");
  const auto text_of = [&](const char* name) {
    const auto it = by_name.find(name);
    if (it == by_name.end())
      throw BackupError(std::string("not a hydroctl backup (no ") + name + " in the archive)");
    if (it->second.size > (1u << 20))
      throw BackupError(std::string("member ") + name + " is too big");
    std::string s(it->second.size, '\0');
    ::lseek(in.fd(), static_cast<off_t>(it->second.offset), SEEK_SET);
    in.read(s.data(), s.size());
    return s;
  };
  const auto manifest = text_of(kManifest);
  auto recorded = text_of(kManifestSum);
  while (!recorded.empty() && (recorded.back() == '\n' || recorded.back() == ' '))
    recorded.pop_back();
  {
    Sha256 sum;
    sum.add(manifest.data(), manifest.size());
    if (sum.hex() != recorded)
      throw BackupError("member " + std::string(kManifest) +
                        " is damaged (its SHA-256 is not the one in " + kManifestSum + ")");
  }
  Verified v{path, parse_manifest(manifest), {}};
  std::vector<std::string> problems;
  std::set<std::string> listed{kManifest, kManifestSum};
  bool has_history = false;
  for (const auto& m : v.manifest.members) {
    listed.insert(m.name);
    if (!safe_name(m.name)) {
      problems.push_back("member " + m.name +
                         ": not a name a backup has (outside state/ and config/)");
      continue;
    }
    has_history = has_history || m.name == kHistoryMember;
    const auto it = by_name.find(m.name);
    if (it == by_name.end()) {
      problems.push_back("member " + m.name + " is missing (the manifest lists it)");
      continue;
    }
    if (it->second.size != m.size) {
      problems.push_back("member " + m.name + " has " + std::to_string(it->second.size) +
                         " bytes, the manifest says " + std::to_string(m.size));
      continue;
    }
    if (sha256_range(in, it->second.offset, it->second.size, -1, m.name) != m.sha256) {
      problems.push_back("member " + m.name + " is damaged (its SHA-256 is not the manifest's)");
      continue;
    }
    v.offsets[m.name] = it->second.offset;
  }
  for (const auto& e : entries)
    if (!listed.count(e.name)) problems.push_back("member " + e.name + " is not in the manifest");
  if (!has_history) problems.push_back("member " + std::string(kHistoryMember) + " is missing");
  if (problems.empty()) {
    // Each database as SQLite itself sees it, on a copy of the member.
    std::error_code ec;
    fs::create_directories(scratch_dir, ec);
    for (const auto& m : v.manifest.members) {
      if (!m.name.ends_with(".sqlite")) continue;
      const auto copy =
          (fs::path(scratch_dir) / ("check-" + fs::path(m.name).filename().string())).string();
      try {
        extract_member(v, m, copy);
        if (const auto r = integrity_check(copy); r != "ok")
          problems.push_back("member " + m.name + " fails PRAGMA integrity_check: " + r);
      } catch (const BackupError& e) {
        problems.push_back("member " + m.name + ": " + e.what());
      }
      fs::remove(copy, ec);
    }
    fs::remove(scratch_dir, ec);
  }
  if (!problems.empty()) {
    std::string msg;
    for (const auto& p : problems) msg += (msg.empty() ? "" : "\n  ") + p;
    throw BackupError(msg);
  }
  return v;
}

}  // namespace

Verified verify_archive(const std::string& path, const std::string& scratch_dir) {
  try {
    File in(path, O_RDONLY);
    return check_archive(in, path, scratch_dir);
  } catch (const BackupError& e) {
    throw BackupError(path + ": refused, nothing was changed:\n  " + e.what());
  }
}

void extract_member(const Verified& archive, const Member& member, const std::string& dest) {
  File in(archive.path, O_RDONLY);
  File out(dest, O_WRONLY | O_CREAT | O_TRUNC, 0640);
  if (sha256_range(in, archive.offsets.at(member.name), member.size, out.fd(), member.name) !=
      member.sha256)
    throw BackupError("member " + member.name + " changed while it was extracted");
  fsync_fd(out.fd(), dest);
}

}  // namespace hydro::backup
