#pragma once
// `hydroctl history --svg`: pH, TDS and volume over time with the band
// shaded and the doses marked, like the paper's time responses (Figs. 11-13).
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace hydro::cli {

// The band in force (status `band`), shaded behind pH and TDS.
struct PlotBand {
  double ph_min = 0, ph_max = 0, tds_min_ppm = 0, tds_max_ppm = 0;
  std::string source;  // "config" or "operator", as status names it
};

// `result` is a whole history reply (every page merged). The x axis runs from
// the first to the last reading or dose in it; [since_ms, until_ms] only when
// it holds none. Times are shown in the local zone (TZ), which is named.
std::string history_svg(const nlohmann::json& result, const std::optional<PlotBand>& band,
                        std::int64_t since_ms, std::int64_t until_ms);

// Where each dose label goes: the row (0 = top) of a label starting at
// `left[i]` pixels and `width[i]` wide, so that no two in a row overlap (a gap
// of `gap` at least); nullopt when some label would need more than `rows`
// rows, and the panel lists the doses in its legend instead.
std::optional<std::vector<int>> stagger_labels(const std::vector<double>& left,
                                               const std::vector<double>& width, int rows,
                                               double gap);

}  // namespace hydro::cli
