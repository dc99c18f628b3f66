#pragma once
// Crop profiles and band schedules (docs/profiles.md). Pure: given the
// config, the operator's choice and a local day, which profile and band are
// in force. No clock inside: the app passes core::local_day(now) and asks
// again when the day changes (local midnight).
#include <nlohmann/json_fwd.hpp>

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "hydro/common/config_reader.hpp"
#include "hydro/core/config.hpp"

namespace hydro::core {

// "YYYY-MM-DD" -> days since 1970-01-01 (proleptic Gregorian); nullopt when
// it is not a real date.
std::optional<std::int64_t> day_from_date(std::string_view text);
std::string date_from_day(std::int64_t day);

// Root key `crop`. Every error names its JSON path.
CropConfig read_crop_config(hydro::config::ObjectReader r, hydro::config::Issues& issues);

// "lettuce/seedling"
std::string label(const crops::Stage& s);
Band band_of(const crops::Stage& s, conductivity::TdsScale scale);
// A band as the socket and the CLI show it (ppm and mS/cm).
nlohmann::json to_json(const Band& b, conductivity::TdsScale scale);
// The built-in stages, every crop's or only `crop`'s, as `profile list` and
// `profile show` give them: hydrod answers with these, and hydroctl prints
// them itself when no hydrod is running.
nlohmann::json profile_rows(std::optional<std::string_view> crop, conductivity::TdsScale scale);

enum class ProfileSource : std::uint8_t { operator_choice, schedule, fixed };
const char* to_string(ProfileSource s);

struct ActiveProfile {
  const crops::Stage* stage = nullptr;
  ProfileSource source = ProfileSource::fixed;
  std::optional<std::int64_t> days_since_planting;  // when crop.planted is set
  std::optional<std::int64_t> next_change_day;      // when the schedule moves on next
};

// The profile in force on local day `day`: the operator's choice, else the
// schedule entry covering the day, else crop.profile; nullopt: none (the
// config's control band).
std::optional<ActiveProfile> active_profile(const CropConfig& cfg, const crops::Stage* operator_choice,
                                            std::int64_t day);

// What was last applied, persisted by the app so a restart neither logs a
// change that did not happen nor misses one that did while it was down.
struct ProfileState {
  const crops::Stage* operator_choice = nullptr;
  std::optional<std::string> applied;  // label(), or nullopt for the config's band
  std::optional<std::int64_t> day;     // the local day it was decided for
};
nlohmann::json to_json(const ProfileState& s);
// Throws std::runtime_error naming the bad field (an unknown crop too).
ProfileState profile_state_from_json(const nlohmann::json& j);

// One decision of the tracker: the profile to apply and whether it differs
// from what was applied before (a change to log and to hand the core).
struct ProfileDecision {
  std::optional<ActiveProfile> active;
  std::optional<std::string> from;  // the label before, when changed
  bool changed = false;
};
// Decides for local day `day` and records it in `state`. Called at start,
// at every tick (cheap: nothing happens until the day or the choice moves),
// after `profile set` and after a reload.
ProfileDecision decide_profile(const CropConfig& cfg, ProfileState& state, std::int64_t day);

}  // namespace hydro::core
