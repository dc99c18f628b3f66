#include "hydro/app/grower.hpp"

#include <spdlog/spdlog.h>

#include "hydro/app/probe_health.hpp"
#include "hydro/common/reply.hpp"
#include "hydro/core/probe_health.hpp"
#include "record.hpp"

namespace hydro::app {

using nlohmann::json;

namespace {

constexpr const char* kProfileKey = "profile";
constexpr std::int64_t kProbeCheckMs = 60'000;

}  // namespace

Grower::Grower(const HydrodConfig& config, core::Controller& controller, Executor& executor,
               history::Writer& history, const CalibrationService& calibration)
    : config_(config),
      controller_(controller),
      executor_(executor),
      history_(history),
      calibration_(calibration) {}

void Grower::save(const char* key, const json& value) {
  record(key, [&] { history_.save_state(key, value); });
}

void Grower::restore() {
  // At start-up, before the loop runs: it waits for the writer.
  if (auto saved = history_.call([](history::History& h) { return h.load_state(kProfileKey); })) {
    try {
      profile_state_ = core::profile_state_from_json(*saved);
    } catch (const std::exception& e) {
      // Only the operator's choice is lost: the schedule still applies.
      spdlog::error("profile: {}; the config's schedule applies", e.what());
      profile_state_ = {};
    }
  }
}

void Grower::apply_profile(const core::Now& n, bool force) {
  const auto day = core::local_day(n);
  if (!force && profile_day_ == day) return;
  profile_day_ = day;
  const auto& cfg = config_.controller;
  if (force) save(history::kTdsScaleKey, conductivity::ppm_per_ms_cm(cfg.sensors.tds_scale));
  const auto d = core::decide_profile(cfg.crop, profile_state_, day);
  std::optional<core::Band> band;
  if (d.active) band = core::band_of(*d.active->stage, cfg.sensors.tds_scale);
  const std::string to = d.active ? core::label(*d.active->stage) : "the config's band";
  // Unchanged (a restart, a reload, a new day of the same stage): restored
  // silently. A change, even one that came due while hydrod was down, is
  // logged now.
  auto r = controller_.set_profile_band(n, band, d.changed ? "profile " + to : "");
  if (!r.ok) {
    spdlog::error("profile {}: {}", to, r.error);  // the table's rows are checked at compile time
    return;
  }
  if (d.changed) {
    spdlog::info("profile: {} -> {}", d.from.value_or("the config's band"), to);
    json event = {{"type", "profile_changed"},
                  {"from", d.from ? json(*d.from) : json(nullptr)},
                  {"to", d.active ? json(to) : json(nullptr)},
                  {"source", d.active ? json(core::to_string(d.active->source)) : json(nullptr)},
                  {"band", core::to_json(controller_.band(), cfg.sensors.tds_scale)}};
    executor_.emit(std::move(event));
  }
  executor_.apply(r.actions);
  // The schedule decides again after a restart; only a `profile set` is lost.
  save(kProfileKey, core::to_json(profile_state_));
}

json Grower::profile_json(const core::Now& n) const {
  const auto& crop = config_.controller.crop;
  const auto active = core::active_profile(crop, profile_state_.operator_choice, core::local_day(n));
  const auto date = [](std::optional<std::int64_t> day) {
    return day ? json(core::date_from_day(*day)) : json(nullptr);
  };
  json j = {{"profile", nullptr}, {"stage", nullptr}, {"source", nullptr},
            {"days_since_planting", nullptr}, {"next_change", nullptr},
            {"planted", date(crop.planted_day)}};
  if (active) {
    j["profile"] = active->stage->crop;
    j["stage"] = active->stage->stage;
    j["source"] = core::to_string(active->source);
    j["days_since_planting"] = active->days_since_planting ? json(*active->days_since_planting) : json();
    j["next_change"] = active->source == core::ProfileSource::operator_choice
                           ? json(nullptr)
                           : date(active->next_change_day);
  }
  return j;
}

json Grower::profile_command(const json& id, const ProfileCmd& cmd, const core::Now& n) {
  const auto scale = config_.controller.sensors.tds_scale;
  switch (cmd.action) {
    case ProfileAction::list:
    case ProfileAction::show: {
      const auto crop = cmd.action == ProfileAction::list
                            ? std::nullopt
                            : std::optional<std::string_view>(cmd.stage->crop);
      return ok_reply(id, {{"profiles", core::profile_rows(crop, scale)},
                           {"tds_scale", conductivity::ppm_per_ms_cm(scale)},
                           {"active", profile_json(n)}});
    }
    case ProfileAction::set:
      profile_state_.operator_choice = cmd.stage;
      break;
    case ProfileAction::clear:
      profile_state_.operator_choice = nullptr;
      break;
  }
  apply_profile(n, true);
  return ok_reply(id, {{"active", profile_json(n)}, {"band", core::to_json(controller_.band(), scale)}});
}

void Grower::update_probe_health(const core::Now& n, bool force) {
  if (!force && probe_checked_ms_ && n.wall_ms - *probe_checked_ms_ < kProbeCheckMs) return;
  probe_checked_ms_ = n.wall_ms;
  const auto alarms = probe_alarms(calibration_.saved(), config_.controller.probe_health, n.wall_ms);
  for (const auto& a : alarms) {
    const bool raised = a.message.has_value();
    auto& was = probe_alarm_raised_[a.code];
    if (was == raised) continue;
    was = raised;
    executor_.apply(controller_.set_app_alarm(n, a.code, a.message).actions);
  }
}

json Grower::probe_health_json(const core::Now& n) const {
  return app::probe_health_json(calibration_.saved(), config_.controller.probe_health, n.wall_ms);
}

}  // namespace hydro::app
