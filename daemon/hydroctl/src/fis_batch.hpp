#pragma once
// `hydroctl fis eval --batch` (fis_batch.cpp): CSV 'ph,tds' lines in, CSV
// 'ph,tds,ph_up_ms,ph_down_ms,ab_mix_ms' out, bad lines reported on err.
#include <iosfwd>

#include "hydro/fis/fis.hpp"

namespace hydro::fis {

// Returns the exit code: 0, or 1 when any line was bad (not evaluated).
int eval_batch(const DosingFis& fis, std::istream& in, std::ostream& out, std::ostream& err);

}  // namespace hydro::fis
