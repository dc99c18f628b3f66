#include "hydro/core/profiles.hpp"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <stdexcept>

#include "hydro/common/json_text.hpp"
#include "hydro/core/controller.hpp"
#include "text.hpp"

namespace hydro::core {

using hydro::config::Issues;
using hydro::config::ObjectReader;
using nlohmann::json;

namespace {

// Howard Hinnant's days_from_civil / civil_from_days.
constexpr std::int64_t days_from_civil(std::int64_t y, unsigned m, unsigned d) {
  y -= m <= 2;
  const std::int64_t era = (y >= 0 ? y : y - 399) / 400;
  const auto yoe = static_cast<unsigned>(y - era * 400);
  const unsigned doy = (153 * (m > 2 ? m - 3 : m + 9) + 2) / 5 + d - 1;
  const unsigned doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + static_cast<std::int64_t>(doe) - 719468;
}

std::string stage_list(std::string_view crop) {
  std::string out;
  for (const auto& s : crops::kStages)
    if (s.crop == crop) out += (out.empty() ? "" : ", ") + std::string(s.stage);
  return out;
}

std::string crop_list() {
  std::string out;
  for (auto c : crops::kCropNames) out += (out.empty() ? "" : ", ") + std::string(c);
  return out;
}

// `profile` and optional `stage` of one object; nullptr (and an error) when
// they name nothing in the table.
const crops::Stage* read_stage(ObjectReader& r, bool required) {
  if (!required && !r.has("profile")) {
    if (r.has("stage")) r.error("stage", "needs a profile");
    return nullptr;
  }
  const std::string crop = r.required_string("profile");
  const std::string stage = r.string("stage", "");
  if (crop.empty()) return nullptr;  // required_string reported it
  if (crops::default_stage(crop) == nullptr) {
    r.error("profile",
            "must be one of " + crop_list() + ", got \"" + json_text::printable(crop, 32) + "\"");
    return nullptr;
  }
  const crops::Stage* s = stage.empty() ? crops::default_stage(crop) : crops::find(crop, stage);
  if (s == nullptr)
    r.error("stage", crop + " has the stages " + stage_list(crop) + ", got \"" +
                         json_text::printable(stage, 32) + "\"");
  return s;
}

std::optional<std::int64_t> read_date(ObjectReader& r, std::string_view key) {
  if (!r.has(key)) return std::nullopt;
  const std::string text = r.required_string(key);
  auto day = day_from_date(text);
  if (!day)
    r.error(key, "must be a date YYYY-MM-DD, got \"" + json_text::printable(text, 32) + "\"");
  return day;
}

}  // namespace

std::optional<std::int64_t> day_from_date(std::string_view t) {
  if (t.size() != 10 || t[4] != '-' || t[7] != '-') return std::nullopt;
  auto digits = [&](std::size_t from, std::size_t n) -> std::optional<int> {
    int v = 0;
    for (std::size_t i = from; i < from + n; ++i) {
      if (t[i] < '0' || t[i] > '9') return std::nullopt;
      v = v * 10 + (t[i] - '0');
    }
    return v;
  };
  const auto y = digits(0, 4), m = digits(5, 2), d = digits(8, 2);
  if (!y || !m || !d || *m < 1 || *m > 12 || *d < 1) return std::nullopt;
  const bool leap = (*y % 4 == 0 && *y % 100 != 0) || *y % 400 == 0;
  constexpr int kDays[] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  if (*d > kDays[*m - 1] + (*m == 2 && leap ? 1 : 0)) return std::nullopt;
  return days_from_civil(*y, static_cast<unsigned>(*m), static_cast<unsigned>(*d));
}

std::string date_from_day(std::int64_t z) {
  z += 719468;
  const std::int64_t era = (z >= 0 ? z : z - 146096) / 146097;
  const auto doe = static_cast<unsigned>(z - era * 146097);
  const unsigned yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const unsigned doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const unsigned mp = (5 * doy + 2) / 153;
  const unsigned d = doy - (153 * mp + 2) / 5 + 1;
  const unsigned m = mp < 10 ? mp + 3 : mp - 9;
  const std::int64_t y = static_cast<std::int64_t>(yoe) + era * 400 + (m <= 2);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%04lld-%02u-%02u", static_cast<long long>(y), m, d);
  return buf;
}

CropConfig read_crop_config(ObjectReader r, Issues& issues) {
  CropConfig c;
  c.fixed = read_stage(r, false);
  c.planted_day = read_date(r, "planted");
  if (const auto* arr = r.array("schedule", false)) {
    const auto path = r.child_path("schedule");
    for (std::size_t i = 0; i < arr->size(); ++i) {
      const auto at = hydro::config::index(path, i);
      ObjectReader o(&(*arr)[i], at, issues);
      ScheduleEntry e;
      e.stage = read_stage(o, true);
      const auto from = read_date(o, "from");
      std::optional<std::int64_t> start = from;
      if (o.has("day")) {
        const auto day = o.integer("day", 0, 0, 3650);
        if (from) o.error("day", "give from or day, not both");
        if (!c.planted_day)
          o.error("day", "counts days since crop.planted, which is not set");
        else
          start = *c.planted_day + day;
      } else if (!from) {
        o.error("from", "is required (a date YYYY-MM-DD), or day (days since crop.planted)");
      }
      e.until_day = read_date(o, "until");
      o.finish();
      if (!start || e.stage == nullptr) continue;
      e.from_day = *start;
      if (e.until_day && *e.until_day < e.from_day)
        issues.error(at + ".until", "must not be before the entry's first day " + date_from_day(e.from_day));
      if (!c.schedule.empty()) {
        const auto& prev = c.schedule.back();
        if (e.from_day <= prev.from_day)
          issues.error(at, "starts " + date_from_day(e.from_day) + ", not after the entry before (" +
                               date_from_day(prev.from_day) + "): list entries in order");
        else if (prev.until_day && *prev.until_day >= e.from_day)
          issues.error(at, "starts " + date_from_day(e.from_day) + ", inside the entry before (until " +
                               date_from_day(*prev.until_day) + ")");
      }
      c.schedule.push_back(e);
    }
  }
  r.finish();
  return c;
}

std::string label(const crops::Stage& s) { return std::string(s.crop) + "/" + std::string(s.stage); }

Band band_of(const crops::Stage& s, conductivity::TdsScale scale) {
  return {s.ph_min, s.ph_max, conductivity::ppm_from_ec_ms_cm(s.ec_min_ms_cm, scale),
          conductivity::ppm_from_ec_ms_cm(s.ec_max_ms_cm, scale)};
}

nlohmann::json to_json(const Band& b, conductivity::TdsScale scale) {
  return {{"ph_min", b.ph_min},
          {"ph_max", b.ph_max},
          {"tds_min_ppm", b.tds_min_ppm},
          {"tds_max_ppm", b.tds_max_ppm},
          {"ec_min_ms_cm", conductivity::ec_ms_cm_from_ppm(b.tds_min_ppm, scale)},
          {"ec_max_ms_cm", conductivity::ec_ms_cm_from_ppm(b.tds_max_ppm, scale)}};
}

nlohmann::json profile_rows(std::optional<std::string_view> crop, conductivity::TdsScale scale) {
  auto rows = nlohmann::json::array();
  for (const auto& s : crops::kStages) {
    if (crop && s.crop != *crop) continue;
    auto j = to_json(band_of(s, scale), scale);
    j["profile"] = s.crop;
    j["stage"] = s.stage;
    j["source"] = s.source;
    rows.push_back(std::move(j));
  }
  return rows;
}

const char* to_string(ProfileSource s) {
  switch (s) {
    case ProfileSource::operator_choice: return "operator";
    case ProfileSource::schedule: return "schedule";
    case ProfileSource::fixed: return "config";
  }
  return "?";
}

std::optional<ActiveProfile> active_profile(const CropConfig& cfg, const crops::Stage* operator_choice,
                                            std::int64_t day) {
  ActiveProfile a;
  if (cfg.planted_day && day >= *cfg.planted_day) a.days_since_planting = day - *cfg.planted_day;
  // The entry in force is the last one started; it lasts until its `until`
  // or the next entry's start, whichever is first. Outside: crop.profile.
  const ScheduleEntry* last = nullptr;
  for (const auto& e : cfg.schedule) {
    if (e.from_day > day) {
      a.next_change_day = e.from_day;
      break;
    }
    last = &e;
  }
  if (last != nullptr && (!last->until_day || day <= *last->until_day)) {
    a.stage = last->stage;
    a.source = ProfileSource::schedule;
    if (last->until_day && (!a.next_change_day || *last->until_day + 1 < *a.next_change_day))
      a.next_change_day = *last->until_day + 1;
  } else {
    a.stage = cfg.fixed;
    a.source = ProfileSource::fixed;
  }
  if (operator_choice != nullptr) {
    a.stage = operator_choice;
    a.source = ProfileSource::operator_choice;
  }
  if (a.stage == nullptr) return std::nullopt;
  return a;
}

json to_json(const ProfileState& s) {
  json choice = nullptr;
  if (s.operator_choice)
    choice = {{"profile", s.operator_choice->crop}, {"stage", s.operator_choice->stage}};
  return {{"operator_choice", choice},
          {"applied", s.applied ? json(*s.applied) : json(nullptr)},
          {"day", s.day ? json(*s.day) : json(nullptr)}};
}

ProfileState profile_state_from_json(const json& j) {
  ProfileState s;
  try {
    if (const auto& c = j.at("operator_choice"); !c.is_null()) {
      const auto crop = c.at("profile").get<std::string>(), stage = c.at("stage").get<std::string>();
      s.operator_choice = crops::find(crop, stage);
      if (s.operator_choice == nullptr)
        throw std::runtime_error("saved profile: no profile " + crop + "/" + stage);
    }
    if (const auto& a = j.at("applied"); !a.is_null()) s.applied = a.get<std::string>();
    if (const auto& d = j.at("day"); !d.is_null()) {
      if (!d.is_number_integer()) throw std::runtime_error("saved profile: day must be an integer");
      s.day = d.get<std::int64_t>();
    }
  } catch (const json::exception& e) {
    throw std::runtime_error(std::string("saved profile: ") + e.what());
  }
  return s;
}

ProfileDecision decide_profile(const CropConfig& cfg, ProfileState& state, std::int64_t day) {
  ProfileDecision d;
  d.active = active_profile(cfg, state.operator_choice, day);
  std::optional<std::string> now_label;
  if (d.active) now_label = label(*d.active->stage);
  d.changed = now_label != state.applied;
  if (d.changed) d.from = state.applied;
  state.applied = now_label;
  state.day = day;
  return d;
}

// ---- the controller's side: the band a profile gives ----

Controller::CommandResult Controller::set_profile_band(const Now& now, std::optional<Band> b,
                                                      const std::string& label) {
  if (b)
    if (auto err = validate_band(*b)) return {false, *err, {}};
  Actions out;
  const bool changed = profile_band_.has_value() != b.has_value() ||
                       (b && (b->ph_min != profile_band_->ph_min || b->ph_max != profile_band_->ph_max ||
                              b->tds_min_ppm != profile_band_->tds_min_ppm ||
                              b->tds_max_ppm != profile_band_->tds_max_ppm));
  profile_band_ = b;
  if (!label.empty()) {
    // A new stage is a new target: an operator's set_band gives way to it.
    if (ps_.band) {
      ps_.band.reset();
      touch();
    }
    const Band& now_band = band();
    out.push_back(CycleEvent{state_, state_,
                             label + ": band pH " + detail::num(now_band.ph_min) + "-" +
                                 detail::num(now_band.ph_max) + ", TDS " +
                                 detail::fixed(now_band.tds_min_ppm, 0) + "-" +
                                 detail::fixed(now_band.tds_max_ppm, 0) + " ppm"});
  }
  // The band only gates the FIS: a new band is decided on at the next
  // measurement, through the same plan() and caps as any other.
  if (changed || !label.empty()) advance(now, out);
  return {true, {}, std::move(out)};
}

}  // namespace hydro::core
