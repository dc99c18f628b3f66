#pragma once
// hydrod's grower features beside the core: the crop profile in force
// (docs/profiles.md) and probe health (docs/control.md, "Probe health"). The
// decisions are pure (core/profiles.cpp, app/probe_health.cpp); this applies
// them to the controller through the executor, logs them and keeps their
// state in the history.
#include <nlohmann/json.hpp>

#include <cstdint>
#include <map>
#include <optional>
#include <string>

#include "hydro/app/calibration_service.hpp"
#include "hydro/app/executor.hpp"
#include "hydro/app/requests.hpp"
#include "hydro/config/hydrod.hpp"
#include "hydro/core/controller.hpp"
#include "hydro/core/profiles.hpp"
#include "hydro/history/writer.hpp"

namespace hydro::app {

class Grower {
 public:
  Grower(const HydrodConfig& config, core::Controller& controller, Executor& executor,
         history::Writer& history, const CalibrationService& calibration);

  // The operator's profile choice saved by the last run.
  void restore();
  // The profile for today's local date; `force`: not only at a new local day
  // (start, reload, a `profile` command).
  void apply_profile(const core::Now& n, bool force);
  // probe_worn / calibration_due, checked once a minute unless forced.
  void update_probe_health(const core::Now& n, bool force);
  nlohmann::json profile_command(const nlohmann::json& id, const ProfileCmd& cmd,
                                 const core::Now& n);
  [[nodiscard]] nlohmann::json profile_json(const core::Now& n) const;
  [[nodiscard]] nlohmann::json probe_health_json(const core::Now& n) const;

 private:
  void save(const char* key, const nlohmann::json& value);

  const HydrodConfig& config_;
  core::Controller& controller_;
  Executor& executor_;
  history::Writer& history_;
  const CalibrationService& calibration_;
  core::ProfileState profile_state_;
  std::optional<std::int64_t> profile_day_;  // the local day the profile was decided for
  std::optional<std::int64_t> probe_checked_ms_;
  std::map<std::string, bool> probe_alarm_raised_;  // by code, as last handed to the core
};

}  // namespace hydro::app
