#pragma once
// The real FIS (hydro::fis) bound as the controller's FisFunction, as hydrod
// binds it: the shipped default (config/hydroctl.json), or any fis section.
#include <hydro/fis/fis.hpp>

#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "hydro/core/controller.hpp"

namespace hydro::core::testing {

inline FisFunction real_fis(const nlohmann::json* section = nullptr) {
  hydro::config::Issues issues;
  auto fis = hydro::fis::parse_dosing_fis(section, "fis", issues);
  EXPECT_TRUE(fis) << issues.str();
  return [f = std::make_shared<hydro::fis::DosingFis>(std::move(*fis))](double ph, double tds) {
    const auto d = (*f)(ph, tds);
    return FisOutput{d.ph_up_ms,    d.ph_down_ms,    d.ab_mix_ms,
                     d.ph_up_fired, d.ph_down_fired, d.ab_mix_fired};
  };
}

// config/paper.json's FIS: the paper's exactly (the shipped one has an `off`
// term, so near the band it doses less).
inline FisFunction paper_fis() {
  const auto root = hydro::config::load_json_file(std::string(HYDRO_SOURCE_DIR) + "/config/paper.json");
  return real_fis(&root.at("fis"));
}

}  // namespace hydro::core::testing
