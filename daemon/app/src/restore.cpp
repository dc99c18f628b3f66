#include "restore.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <stdexcept>

namespace hydro::app {

namespace {

// Dose ids grow with time: a dose recorded this long before the restart
// cannot belong to the day the saved totals count (any UTC offset).
constexpr std::int64_t kCountableMs = 48LL * 3600 * 1000;

}  // namespace

Restored restore_from(history::History& history, std::int64_t wall_ms) {
  Restored r;
  if (auto saved = history.load_state(history::kCoreStateKey)) {
    try {
      r.state = core::persistent_state_from_json(*saved);
    } catch (const std::exception& e) {
      throw std::runtime_error("the saved controller state in " + history.path() +
                               " is unreadable (" + e.what() + "); refusing to start");
    }
  }
  for (const auto& d : history.recover_interrupted(wall_ms)) {
    spdlog::warn("dose {} ({} {} ms) was interrupted by the last shutdown; counted as done",
                 d.id, d.pump, d.pulse_ms);
    if (auto pump = core::pump_from_string(d.pump))
      r.pending.push_back({d.id, *pump, d.pulse_ms, d.volume_ml, d.created_ms});
  }
  // A dose recorded after the last state save that did get stored (the save
  // failed, then hydrod crashed) is in no total: the core counts every id
  // above the saved last_dose_id it is given, so the finished ones join the
  // interrupted ones, and a refused one (refunded) counts 0 ms. The newest
  // is always given, so dose ids never repeat, even from a saved state older
  // than the last dose recorded. Raising last_dose_id here instead would
  // hide these doses from the count.
  const std::int64_t newest = history.max_dose_id();
  for (std::int64_t id = newest; id > r.state.last_dose_id; --id) {
    if (std::any_of(r.pending.begin(), r.pending.end(),
                    [&](const core::PendingDose& p) { return p.dose_id == id; }))
      continue;
    const auto d = history.dose(id);
    if (!d) continue;  // removed by retention
    const bool countable = d->created_ms >= wall_ms - kCountableMs;
    if (!countable && id != newest) break;
    const auto pump = core::pump_from_string(d->pump);
    if (!pump) continue;
    const bool ran = countable && d->state != history::DoseState::rejected;
    if (ran)
      spdlog::warn("dose {} ({} {} ms) is newer than the saved totals; counted", d->id, d->pump,
                   d->pulse_ms);
    r.pending.push_back(
        {d->id, *pump, ran ? d->pulse_ms : 0, ran ? d->volume_ml : 0.0, d->created_ms});
  }
  return r;
}

}  // namespace hydro::app
