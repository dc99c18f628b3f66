#pragma once
// History's times are common's (hydro/common/time_text.hpp): stored as unix
// epoch milliseconds, shown as ISO-8601 UTC with milliseconds.
#include "hydro/common/time_text.hpp"

namespace hydro::history {

using time_text::iso8601_utc;
using time_text::parse_iso8601_utc;

}  // namespace hydro::history
