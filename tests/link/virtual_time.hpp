#pragma once
// Virtual time for the link's pure core, shared by its unit tests and its
// fuzz target (tests/fuzz/link/session_fuzz.cpp).
#include "hydro/link/session.hpp"

#include <algorithm>
#include <chrono>

namespace hydro::link::test {

// Moves `now` on by `d`, firing every deadline on the way as the edge's timer
// would; `run` drains the effects after each tick.
template <class Run>
void advance(Session& session, Session::Time& now, std::chrono::milliseconds d, Run&& run) {
  const Session::Time end = now + d;
  while (auto next = session.next_deadline()) {
    if (*next > end) break;
    now = std::max(now, *next);
    session.tick(now);
    run();
  }
  now = end;
}

}  // namespace hydro::link::test
