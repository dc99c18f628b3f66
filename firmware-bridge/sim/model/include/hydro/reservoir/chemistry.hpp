#pragma once
// Acid-base charge balance of the nutrient solution (see docs/reservoir-model.md).
//
// The solution holds a net strong base cb (strong cations minus strong anions,
// mol/L; negative when strong acid dominates) and weak monoprotic buffer
// acids HA_i (total C_i, pKa_i). Electroneutrality:
//     [H+] + cb = Kw/[H+] + sum_i C_i * Ka_i / (Ka_i + [H+])
// The right side minus the left is strictly decreasing in [H+], so every cb
// has exactly one pH, and the inverse (pH -> cb) is closed form.
#include <span>

namespace hydro::reservoir {

struct BufferSpecies {
  double pka;
  double mol_per_l;
};

inline constexpr double kWaterPkw = 14.0;  // 25 degC; the temperature effect on Kw is neglected
inline constexpr double kMinPh = -1.0;
inline constexpr double kMaxPh = 15.0;

// pH of a solution with net strong base cb_mol_per_l and the given buffers.
[[nodiscard]] double equilibrium_ph(double cb_mol_per_l, std::span<const BufferSpecies> buffers);

// Net strong base that puts a solution with these buffers at ph.
[[nodiscard]] double strong_base_for_ph(double ph, std::span<const BufferSpecies> buffers);

// Buffer capacity beta = d(cb)/d(pH) in mol/L per pH unit.
[[nodiscard]] double buffer_capacity(double ph, std::span<const BufferSpecies> buffers);

}  // namespace hydro::reservoir
