// config/hydroctl.json at the timing of config/demo.json (scripts/demo.sh:
// mixing in seconds), without what a test rig sets (paths, log). Shared by
// the end-to-end runs and the tuner's unit tests, so that both tune on the
// same config.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "hydro/common/config_reader.hpp"

namespace hydro::apptest {

inline nlohmann::json shipped_at_demo_timing() {
  using nlohmann::json;
  json c = config::load_json_file(std::string(HYDRO_SOURCE_DIR) + "/config/hydroctl.json");
  for (const char* k : {"state_dir", "socket", "serial", "log"}) c.erase(k);
  const json demo = config::load_json_file(std::string(HYDRO_SOURCE_DIR) + "/config/demo.json");
  c["sampling"] = demo["sampling"];
  c.merge_patch({{"sensors", demo["sensors"]},
                 {"control",
                  {{"mix_s", demo["control"]["mix_s"]},
                   {"recheck_s", demo["control"]["recheck_s"]},
                   {"settle_samples", demo["control"]["settle_samples"]}}},
                 {"level", {{"mix_after_fill_s", demo["level"]["mix_after_fill_s"]}}},
                 {"history", {{"flush_interval_s", 2}}}});
  return c;
}

}  // namespace hydro::apptest
