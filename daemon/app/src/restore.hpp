#pragma once
// What a restart brings back from the history: the core's saved state, and
// every dose the last run left pending or sent (it may have run in full, so
// the core counts it against the caps), or recorded after the state it saved.
#include <cstdint>
#include <vector>

#include "hydro/core/controller.hpp"
#include "hydro/history/history.hpp"

namespace hydro::app {

struct Restored {
  core::PersistentState state;
  std::vector<core::PendingDose> pending;
};
// Throws std::runtime_error when the saved state is unreadable: starting with
// empty totals could double today's doses.
Restored restore_from(history::History& history, std::int64_t wall_ms);

}  // namespace hydro::app
