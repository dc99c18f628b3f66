#include "hydro/sim/board_peer.hpp"

namespace hydro::sim {

const char* reset_cause_name(ResetCause cause) {
  switch (cause) {
    case ResetCause::power: return "power";
    case ResetCause::external: return "external";
    case ResetCause::watchdog: return "watchdog";
  }
  return "?";
}

}  // namespace hydro::sim
