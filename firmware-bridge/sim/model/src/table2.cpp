#include "hydro/reservoir/table2.hpp"

namespace hydro::reservoir {

namespace {

void run_pump(Reservoir& r, Channel pump, double ms) {
  if (ms <= 0.0) return;
  r.set_pump(pump, true);
  r.step(ms / 1000.0);
  r.set_pump(pump, false);
}

}  // namespace

Table2Result replay(const ReservoirParams& params, const Table2Step& step) {
  ReservoirParams p = params;
  // Losses are minutes-irrelevant here; leave them out so the replay shows
  // the dosing alone.
  p.evaporation_l_per_h = 0.0;
  p.uptake_l_per_h = 0.0;
  Reservoir r(p, step.ph_before, step.tds_before_ppm, kTable2VolumeL);
  run_pump(r, Channel::ph_up, step.ph_up_ms);
  run_pump(r, Channel::ph_down, step.ph_down_ms);
  run_pump(r, Channel::ab_mix, step.ab_mix_ms);
  r.step(kTable2MixS);
  return {r.probe_ph(), r.probe_tds_ppm()};
}

}  // namespace hydro::reservoir
