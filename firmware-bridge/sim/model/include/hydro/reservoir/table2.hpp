#pragma once
// Table II of the paper (the six experiments, one row per control step) and
// a replay of one step through the model: dose as the paper did, mix 60 s,
// read what the probe sees. Used by the calibration tests and by
// reservoir-table2, which prints the comparison table in docs/reservoir-model.md.
#include <array>

#include "hydro/reservoir/reservoir.hpp"

namespace hydro::reservoir {

struct Table2Step {
  int experiment;
  int step;
  double ph_before;
  double ph_after;
  double tds_before_ppm;  // the paper gives TDS only before step 1 and after the last
  double tds_after_ppm;   // step; later steps carry the final value
  double ph_up_ms;
  double ph_down_ms;
  double ab_mix_ms;  // the paper's AB dose per experiment, given with its first step
};

inline constexpr std::array<Table2Step, 10> kTable2 = {{
    {1, 1, 6.35, 6.34, 110, 1124, 0, 0, 4274},
    {2, 1, 6.09, 6.11, 946, 1247, 0, 0, 1083},
    {3, 1, 4.02, 4.96, 272, 1274, 663, 0, 4310},
    {3, 2, 4.96, 6.12, 1274, 1274, 773, 0, 0},
    {4, 1, 4.54, 5.67, 117, 1210, 689, 0, 4370},
    {5, 1, 10.55, 8.67, 324, 1255, 0, 1786, 4261},
    {5, 2, 8.67, 6.83, 1255, 1255, 0, 1085, 0},
    {5, 3, 6.83, 5.72, 1255, 1255, 0, 820, 0},
    {6, 1, 9.46, 7.69, 531, 1300, 0, 1481, 3212},
    {6, 2, 7.69, 6.45, 1300, 1300, 0, 651, 0},
}};

inline constexpr double kTable2VolumeL = 20.0;  // the level control holds ~20 L
inline constexpr double kTable2MixS = 60.0;     // the paper's mixing delay

struct Table2Result {
  double ph;
  double tds_ppm;
};

// Starts at the step's "before" values in 20 L, runs the pumps one after
// the other (the firmware's interlock), then mixes 60 s with every pump off.
[[nodiscard]] Table2Result replay(const ReservoirParams& params, const Table2Step& step);

}  // namespace hydro::reservoir
