// The step a dose makes is not a probe fault, in control-bench's closed loop
// (the real Controller with the real configs against the reservoir model,
// READs every 2 s as the firmware answers them). These starts raised
// sensor_tds or sensor_ph against the controller's own doses before the
// channels expected the step (docs/control.md, "Filter and plausibility").
#include <gtest/gtest.h>

#include <algorithm>
#include <string>

#include "hydro/bench/bench.hpp"

namespace hydro::bench {
namespace {

const std::string kRoot = HYDRO_SOURCE_DIR;

TEST(DoseStep, LargeDosesRaiseNoSensorAlarmInTheBench) {
  struct Case {
    const char* policy;
    double ph, tds_ppm;
    const char* what;
  };
  const Case cases[] = {
      {"adaptive", 3.0, 100, "AB mix 3128 ms from 467 ppm (issue: 957 from a median of 521)"},
      {"adaptive", 9.0, 100, "pH Down from 8.7 and AB mix from 100 ppm"},
      {"adaptive", 11.0, 1300, "three pH Down doses from pH 11"},
      {"paper", 3.0, 100, "pH Up 1255 ms from pH 3, AB mix 4521 ms"},
      {"mycodo", 3.0, 1300, "a proportional pH Up from pH 3"},
  };
  const auto policies = load_policies(kRoot + "/tests/bench/control-bench/policies.json");
  for (const auto& c : cases) {
    const auto named = std::find_if(policies.begin(), policies.end(),
                                    [&](const PolicySpec& s) { return s.name == c.policy; });
    ASSERT_NE(named, policies.end()) << c.policy;
    const auto p = prepare_policy(*named, kRoot);
    ASSERT_TRUE(p.config) << p.unavailable;
    RunSpec spec;
    spec.plant.name = "calibrated";
    spec.start = {c.ph, c.tds_ppm, "dose step"};
    const auto r = run_one(p, spec);
    std::string alarms;
    for (const auto& a : r.alarms) alarms += a + "; ";
    EXPECT_EQ(alarms.find("sensor_"), std::string::npos)
        << c.policy << " from pH " << c.ph << ", " << c.tds_ppm << " ppm (" << c.what << "): " << alarms;
    EXPECT_FALSE(r.doses.empty()) << c.policy;
  }
}

}  // namespace
}  // namespace hydro::bench
