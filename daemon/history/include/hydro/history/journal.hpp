#pragma once
// The part of the history that carrying out the core's actions writes and
// reads back. History implements it; the app's Executor takes it by this
// interface so its tests can record into a fake and check what was written.
// Every call may throw (a disk error): callers decide what must not proceed.
#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "hydro/history/read.hpp"

namespace hydro::history {

class Journal {
 public:
  virtual ~Journal() = default;

  // Once the pending dose is durable (error empty) or cannot be recorded
  // (error says why); only then may its PULSE be sent. History calls it
  // before returning, Writer later, on the loop.
  using Recorded = std::function<void(std::string error)>;
  virtual void dose_pending(const DoseRecord& dose, Recorded done) = 0;
  virtual void dose_sent(std::int64_t dose_id, std::int64_t wall_ms) = 0;
  virtual void dose_done(std::int64_t dose_id, std::int64_t wall_ms) = 0;
  virtual void dose_rejected(std::int64_t dose_id, std::int64_t wall_ms,
                             const std::string& error) = 0;
  virtual void dose_interrupted(std::int64_t dose_id, std::int64_t wall_ms,
                                const std::string& error) = 0;

  virtual void alarm_raised(std::int64_t alarm_id, std::string_view code, std::string_view message,
                            std::int64_t wall_ms) = 0;
  virtual void alarm_cleared(std::int64_t alarm_id, std::int64_t wall_ms,
                             std::string_view reason) = 0;
  virtual void cycle_event(std::int64_t wall_ms, std::string_view from_state,
                           std::string_view to_state, std::string_view detail) = 0;
  virtual std::int64_t fill_started(std::int64_t wall_ms, std::optional<double> start_volume_l,
                                    std::string_view reason) = 0;
  virtual void fill_finished(std::int64_t fill_id, std::int64_t wall_ms,
                             std::optional<double> end_volume_l, std::string_view outcome) = 0;

  virtual nlohmann::json append_event(std::int64_t wall_ms, nlohmann::json event) = 0;
  virtual std::vector<nlohmann::json> events_after(std::int64_t after_seq, std::size_t limit) = 0;

  virtual void save_state(std::string_view key, const nlohmann::json& value) = 0;
};

}  // namespace hydro::history
