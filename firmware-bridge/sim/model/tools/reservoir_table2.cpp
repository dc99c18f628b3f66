// Prints, for every Table II step, the paper's before/after pH and TDS beside
// the model's (Markdown; pasted into docs/reservoir-model.md).
#include <cmath>
#include <cstdio>

#include "hydro/reservoir/table2.hpp"

int main() {
  using namespace hydro::reservoir;
  const ReservoirParams params;
  std::printf("| exp.step | pH Up ms | pH Down ms | AB ms | pH before | pH after (paper) | pH after (model) | error "
              "| TDS before | TDS after (paper) | TDS after (model) |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
  double sum_sq = 0.0;
  double worst = 0.0;
  for (const auto& s : kTable2) {
    const auto r = replay(params, s);
    const double err = r.ph - s.ph_after;
    sum_sq += err * err;
    worst = std::fmax(worst, std::fabs(err));
    std::printf("| %d.%d | %.0f | %.0f | %.0f | %.2f | %.2f | %.2f | %+.2f | %.0f | %.0f | %.0f |\n", s.experiment,
                s.step, s.ph_up_ms, s.ph_down_ms, s.ab_mix_ms, s.ph_before, s.ph_after, r.ph, err,
                s.tds_before_ppm, s.tds_after_ppm, r.tds_ppm);
  }
  std::printf("\npH error: rms %.3f, worst %.2f over %zu steps\n", std::sqrt(sum_sq / kTable2.size()), worst,
              kTable2.size());
  return 0;
}
