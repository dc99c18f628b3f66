#pragma once
// hydrod's history: a SQLite file (WAL) in the state directory holding every
// reading, dose, cycle transition, alarm, fill and event, and the core's
// persistent state. Plain synchronous calls; the app calls flush() from a
// timer every HistoryConfig::flush_interval_s; RetentionWorker applies the
// retention rules daily, off the loop (apply_retention() here is the same
// job on this connection, for tools and tests).
//
// Every method throws HistoryError on a database failure, with the file name
// and SQLite's message. Times are unix epoch milliseconds (wall clock).
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "hydro/config/history.hpp"
#include "hydro/history/journal.hpp"
#include "hydro/history/read.hpp"

namespace hydro::history {

struct Reading {
  std::int64_t wall_ms = 0;
  // nullopt = unknown or faulty.
  std::optional<double> ph, tds_ppm, temperature_c, volume_l;
  std::optional<int> ph_adc, tds_adc, temp_adc, echo_us;
  // "<sensor>_<fault>" (core::Sensor, core::SensorFault), e.g. "ph_stuck", "volume_na";
  // names must not contain ','.
  std::vector<std::string> faults;
};

struct RetentionStats {
  std::int64_t readings_thinned = 0;
  std::int64_t readings_deleted = 0;
  std::int64_t records_deleted = 0;  // doses, cycles, alarms, fills, events
};

struct Impl;

// Throws HistoryError unless `event` is an object with a non-empty string
// "type": what append_event stores.
void check_event(const nlohmann::json& event);

class History final : public Journal {
 public:
  static constexpr int kSchemaVersion = history::kSchemaVersion;

  // Opens (creating if absent) and migrates the database. The directory must
  // exist. Throws HistoryError when the file cannot be opened or written, is
  // not a database, or has a schema newer than this build.
  History(HistoryConfig config, const std::string& state_dir);
  ~History() override;  // flushes buffered readings; errors are swallowed (nothrow)
  History(const History&) = delete;
  History& operator=(const History&) = delete;

  [[nodiscard]] const std::string& path() const;
  [[nodiscard]] const HistoryConfig& config() const;

  // ---- readings: buffered ----
  // Appends to the in-memory buffer; writes the batch when it reaches
  // batch_rows. Not visible to queries on other connections before flush().
  void add_reading(const Reading& reading);
  void flush();  // one transaction for all buffered readings
  [[nodiscard]] std::size_t buffered_readings() const;

  // ---- doses: durable at once ----
  // Before the PULSE is sent; the record's state must be pending.
  void dose_pending(const DoseRecord& dose);
  void dose_pending(const DoseRecord& dose, Recorded done) override;
  void dose_sent(std::int64_t dose_id, std::int64_t wall_ms) override;
  void dose_done(std::int64_t dose_id, std::int64_t wall_ms) override;
  void dose_rejected(std::int64_t dose_id, std::int64_t wall_ms, const std::string& error) override;
  void dose_interrupted(std::int64_t dose_id, std::int64_t wall_ms, const std::string& error) override;
  // At startup: every dose left pending or sent by a previous run is marked
  // interrupted (it may have run in full) and returned so the core counts
  // it against the caps. Running fills are marked interrupted too.
  std::vector<DoseRecord> recover_interrupted(std::int64_t wall_ms);
  std::optional<DoseRecord> dose(std::int64_t dose_id);
  std::int64_t max_dose_id();  // 0 if none

  // ---- alarms, cycles, fills: durable at once ----
  void alarm_raised(std::int64_t alarm_id, std::string_view code, std::string_view message,
                    std::int64_t wall_ms) override;
  void alarm_cleared(std::int64_t alarm_id, std::int64_t wall_ms, std::string_view reason) override;
  void alarm_acked(std::int64_t alarm_id, std::int64_t wall_ms, std::string_view by);
  void cycle_event(std::int64_t wall_ms, std::string_view from_state, std::string_view to_state,
                   std::string_view detail) override;
  std::int64_t fill_started(std::int64_t wall_ms, std::optional<double> start_volume_l,
                            std::string_view reason) override;  // returns the fill id
  // With the id given (Writer allocates ids ahead of the write).
  void fill_started(std::int64_t fill_id, std::int64_t wall_ms,
                    std::optional<double> start_volume_l, std::string_view reason);
  // outcome: core::FillOutcome's names, or "interrupted" (a restart cut it).
  void fill_finished(std::int64_t fill_id, std::int64_t wall_ms,
                     std::optional<double> end_volume_l, std::string_view outcome) override;

  // ---- events (docs/socket.md, MQTT) ----
  // Stores the event with the next seq (monotonic across restarts, never
  // reused) and time; returns it with "seq" and "time" set. `event` must be
  // an object with a non-empty string "type".
  nlohmann::json append_event(std::int64_t wall_ms, nlohmann::json event) override;
  // With the seq given (Writer allocates seqs ahead of the write); it must
  // be above every seq used before.
  nlohmann::json append_event(std::int64_t wall_ms, nlohmann::json event, std::int64_t seq);
  // Events with seq > after_seq, oldest first (telemetry replay after an outage).
  std::vector<nlohmann::json> events_after(std::int64_t after_seq, std::size_t limit) override;
  std::int64_t max_event_seq();  // 0 if none
  // The ids the next inserts would get: above every id ever used, even of
  // rows deleted since (AUTOINCREMENT's counters).
  std::int64_t next_event_seq();
  std::int64_t next_fill_id();

  // ---- the core's PersistentState (and any other small JSON blob) ----
  void save_state(std::string_view key, const nlohmann::json& value) override;
  std::optional<nlohmann::json> load_state(std::string_view key);

  // ---- reading back ----
  // Flushes first. Result shape: docs/socket.md `history`.
  nlohmann::json query(const HistoryQuery& q);
  RetentionStats apply_retention(std::int64_t now_ms);

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace hydro::history
