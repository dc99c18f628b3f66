#pragma once
// The read side of hydrod's history (hydro::history_read): what a `history`
// request asks for, the rows it returns (docs/socket.md), and a read-only
// reader of a history file. Only sqlite3 and JSON: no writer, no threads, no
// Asio, so hydroctl reads a copied database without linking the daemon. The
// writer (History, history.hpp) and the daemon's QueryWorker use the same
// code, which is what makes `hydroctl history --db` print what the daemon
// would.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace hydro::history {

// The schema this build writes and reads (history.cpp's migrations).
inline constexpr int kSchemaVersion = 1;

// A database failure, naming the file and SQLite's message.
class HistoryError : public std::runtime_error {
 public:
  explicit HistoryError(const std::string& what, bool busy = false)
      : std::runtime_error(what), busy_(busy) {}
  // Another connection held the lock past the busy timeout: the same write
  // may succeed later.
  [[nodiscard]] bool busy() const { return busy_; }

 private:
  bool busy_ = false;
};

enum class DoseState { pending, sent, done, rejected, interrupted };
const char* to_string(DoseState s);

struct DoseRecord {
  std::int64_t id = 0;  // the core's dose_id
  std::string pump;     // "ph_up", "ph_down", "ab_mix", "water"
  int pulse_ms = 0;
  double volume_ml = 0.0;
  std::string reason;
  DoseState state = DoseState::pending;
  std::int64_t created_ms = 0;
  std::optional<std::int64_t> sent_ms, finished_ms;
  std::string error;  // why rejected / interrupted
};

// The kinds of rows a query returns, in the order a reply lists them.
inline constexpr const char* kKinds[] = {"readings", "doses", "cycles",
                                         "alarms",   "fills", "events"};

// What a `history` request asks for (docs/socket.md).
struct HistoryQuery {
  static constexpr std::int64_t kDefaultSpanMs = 86'400'000;
  static constexpr std::size_t kDefaultLimit = 10'000;
  static constexpr std::size_t kMaxLimit = 100'000;
  static constexpr double kMaxBucketS = 86'400.0 * 31;
  // Rows of all kinds in one reply. A week of readings at the documented
  // limit is ~30 MB of JSON: far past the socket's 4 MiB output cap, so big
  // results come in pages of at most this many rows (~1.5 MB), each reply
  // carrying the request for the next ("next"), which hydroctl follows.
  static constexpr std::size_t kPageRows = 5'000;
  std::int64_t since_ms = 0;
  std::int64_t until_ms = 0;
  std::set<std::string> kinds;  // subset of kKinds; never empty after parsing
  std::size_t limit = kDefaultLimit;
  std::int64_t bucket_ms = 0;   // 0 = raw readings
  // Paging: rows to skip, oldest first, in the first requested kind (in
  // kKinds order) of the selected newest `limit`.
  std::size_t offset = 0;
  std::size_t page_rows = kPageRows;
};

// Parses the arguments of a socket `history` request (the whole request
// object; `id` and `cmd` are ignored). Throws std::invalid_argument naming the
// bad field; the app replies bad_request with its what().
HistoryQuery parse_history_query(const nlohmann::json& request, std::int64_t now_ms);

namespace sql {
class Db;
}

// A history file opened read-only, for a copy taken off the Pi (or the live
// file, beside a running hydrod). Nothing is ever written: see reader.cpp for
// how it avoids leaving -wal/-shm files next to a copy.
// The key hydrod saves the core's persistent state under (History::
// save_state); its "band" is the operator's set_band, null while the
// config's applies. hydroctl history --db reads it for the plot's band.
inline constexpr const char* kCoreStateKey = "core";
// sensors.tds.ec_scale (500, 640, 700), kept by hydrod so readings show EC.
inline constexpr const char* kTdsScaleKey = "tds_scale";

class HistoryReader {
 public:
  // Throws HistoryError naming the file when it does not exist, is not a
  // SQLite database, is not a hydrod history, or has a schema newer than
  // this build reads.
  explicit HistoryReader(const std::string& path);
  ~HistoryReader();
  HistoryReader(const HistoryReader&) = delete;
  HistoryReader& operator=(const HistoryReader&) = delete;

  // The same result as the daemon's `history` reply for the same query.
  nlohmann::json query(const HistoryQuery& q);
  // A small JSON blob the daemon saved (History::save_state), e.g. "core".
  std::optional<nlohmann::json> load_state(std::string_view key);
  // true when opened with immutable=1 (no -wal beside the file).
  [[nodiscard]] bool immutable() const { return immutable_; }

 private:
  bool immutable_ = false;
  std::unique_ptr<sql::Db> db_;
};

}  // namespace hydro::history
