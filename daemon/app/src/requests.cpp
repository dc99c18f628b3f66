#include <utility>

#include "hydro/app/requests.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <sstream>
#include <stdexcept>
#include <variant>

#include "hydro/common/json_text.hpp"
#include "hydro/common/limits.hpp"

namespace hydro::app {

using nlohmann::json;

namespace {

ParsedRequest failure(json id, std::string code, std::string message) {
  return {std::move(id), std::nullopt, std::move(code), std::move(message)};
}

std::string fmt(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

std::string pump_list(bool dosing_only) {
  std::string list;
  for (core::Pump p : core::kPumps)
    if (!dosing_only || core::is_dosing_pump(p))
      list += (list.empty() ? "" : ", ") + std::string(core::to_string(p));
  return list;
}

// The fields of one request, read and range-checked as the table says.
class Args {
 public:
  using Value = std::variant<std::int64_t, double, core::Pump, std::size_t, std::string>;
  explicit Args(const ops::Command& row) : row_(row) {}
  void set(const ops::Field& f, Value v) { values_[slot(f.name)] = v; }
  template <class T>
  [[nodiscard]] std::optional<T> get(std::string_view name) const {
    const auto& v = values_[slot(name)];
    if (!v) return std::nullopt;
    return std::get<T>(*v);
  }

 private:
  [[nodiscard]] std::size_t slot(std::string_view name) const {
    for (std::size_t i = 0; i < row_.fields.size(); ++i)
      if (row_.fields[i].name == name) return i;
    throw std::logic_error("no field " + std::string(name) + " in " + std::string(row_.name));
  }
  static constexpr std::size_t kMaxFields = 8;
  const ops::Command& row_;
  std::array<std::optional<Value>, kMaxFields> values_{};

 public:
  static constexpr bool fits_every_row() {
    for (const auto& c : ops::kCommands)
      if (c.fields.size() > kMaxFields) return false;
    return true;
  }
};
static_assert(Args::fits_every_row(), "a table row has more fields than Args holds");

double upper_limit(const ops::Field& f, const Origin& origin) {
  if (!origin.remote) return f.max;
  switch (f.remote_limit) {
    case ops::RemoteLimit::dose_ms: return std::min<double>(f.max, origin.max_dose_ms);
    case ops::RemoteLimit::dose_ml: return std::min(f.max, origin.max_dose_ml);
    case ops::RemoteLimit::none: break;
  }
  return f.max;
}

void read_field(const ops::Field& f, config::ObjectReader& r, const Origin& origin, Args& args) {
  const std::size_t errors_before = r.issue_count();
  auto ok = [&] { return r.issue_count() == errors_before; };
  switch (f.type) {
    case ops::Type::integer: {
      const auto v = r.integer(f.name, 0, static_cast<std::int64_t>(f.min),
                               static_cast<std::int64_t>(upper_limit(f, origin)));
      if (ok()) args.set(f, v);
      return;
    }
    case ops::Type::number:
      if (auto v = r.optional_number(f.name, f.min, upper_limit(f, origin))) args.set(f, *v);
      return;
    case ops::Type::pump:
    case ops::Type::dosing_pump: {
      const auto name = r.required_string(f.name);
      if (!ok()) return;
      const bool dosing_only = f.type == ops::Type::dosing_pump || origin.remote;
      const auto p = core::pump_from_string(name);
      if (p && (!dosing_only || core::is_dosing_pump(*p)))
        args.set(f, *p);
      else
        r.error(f.name, "must be one of " + pump_list(dosing_only) + ", got \"" +
                            json_text::printable(name, 32) + "\"" +
                            (p && origin.remote ? " (water is never pumped remotely)" : ""));
      return;
    }
    case ops::Type::choice: {
      const auto s = r.choice(f.name, std::string(f.choices.front()), f.choices);
      if (ok()) args.set(f, *ops::choice_index(f, s));
      return;
    }
    case ops::Type::history:
      return;  // the builder hands the request to history::parse_history_query
    case ops::Type::name: {
      const auto name = r.required_string(f.name);
      if (!ok()) return;
      const bool plain = std::all_of(name.begin(), name.end(), [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
      });
      if (const auto n = static_cast<double>(name.size()); plain && n >= f.min && n <= f.max)
        args.set(f, name);
      else
        r.error(f.name, "must be " + fmt(f.min) + "-" + fmt(f.max) +
                            " letters, digits, _ or -, got \"" + json_text::printable(name, 40) +
                            "\"");
      return;
    }
  }
}

// ---- one builder per table row: cross-field rules, then the typed command ----

using Builder = Command (*)(const Args&, config::ObjectReader&);
struct Row {
  std::string_view name;
  Builder build;
};

template <class C>
Command plain(const Args&, config::ObjectReader&) {
  return C{};
}

Command build_dose(const Args& a, config::ObjectReader& r) {
  DoseCmd dose;
  dose.pump = a.get<core::Pump>("pump").value_or(core::Pump::ph_up);
  if (r.has("ms") == r.has("ml")) r.error("ms", "exactly one of ms and ml is required");
  if (auto ms = a.get<std::int64_t>("ms")) dose.pulse_ms = static_cast<int>(*ms);
  dose.volume_ml = a.get<double>("ml");
  return dose;
}

Command build_ack(const Args& a, config::ObjectReader&) {
  return AckCmd{a.get<std::int64_t>("alarm_id").value_or(0)};
}

Command build_set_band(const Args& a, config::ObjectReader& r) {
  SetBandCmd band;
  band.change.ph_min = a.get<double>("ph_min");
  band.change.ph_max = a.get<double>("ph_max");
  band.change.tds_min_ppm = a.get<double>("tds_min_ppm");
  band.change.tds_max_ppm = a.get<double>("tds_max_ppm");
  band.change.ec_min_ms_cm = a.get<double>("ec_min_ms_cm");
  band.change.ec_max_ms_cm = a.get<double>("ec_max_ms_cm");
  bool any = false;
  for (const auto& f : ops::detail::kSetBand) any = any || r.has(f.name);
  if (!any)
    r.error("ph_min", "at least one of ph_min, ph_max, tds_min_ppm, tds_max_ppm, ec_min_ms_cm, "
                      "ec_max_ms_cm is required");
  // EC is converted by the core, at the scale of its config.
  for (auto [ppm, ec] : {std::pair{"tds_min_ppm", "ec_min_ms_cm"}, {"tds_max_ppm", "ec_max_ms_cm"}})
    if (r.has(ppm) && r.has(ec)) r.error(ec, std::string("give ") + ppm + " or " + ec + ", not both");
  // One bound alone is checked against the band in force, by the core.
  const auto& c = band.change;
  if (c.ph_min && c.ph_max && *c.ph_min >= *c.ph_max)
    r.error("ph_min", "must be less than ph_max");
  if (c.tds_min_ppm && c.tds_max_ppm && *c.tds_min_ppm >= *c.tds_max_ppm)
    r.error("tds_min_ppm", "must be less than tds_max_ppm");
  if (c.ec_min_ms_cm && c.ec_max_ms_cm && *c.ec_min_ms_cm >= *c.ec_max_ms_cm)
    r.error("ec_min_ms_cm", "must be less than ec_max_ms_cm");
  return band;
}

Command build_calibrate(const Args& a, config::ObjectReader& r) {
  CalibrateCmd cal;
  cal.sensor = static_cast<CalSensor>(a.get<std::size_t>("sensor").value_or(0));
  cal.action = static_cast<CalAction>(a.get<std::size_t>("action").value_or(0));
  const auto value = a.get<double>("value");
  if (cal.action != CalAction::point) {
    if (r.has("value")) r.error("value", "is only used by action point");
  } else if (!r.has("value")) {
    r.error("value", "is required for action point");
  } else if (value) {
    const bool ph = cal.sensor == CalSensor::ph;
    const double lo = ph ? 0 : 1, hi = ph ? limits::kCalPhMax : limits::kCalTdsMaxPpm;
    if (*value < lo || *value > hi)
      r.error("value", "must be within [" + fmt(lo) + ", " + fmt(hi) + "] for a " +
                           (ph ? "pH" : "TDS (ppm)") + " reference, got " + fmt(*value));
    cal.value = *value;
  }
  return cal;
}

Command build_tune_reset(const Args& a, config::ObjectReader& r) {
  TuneResetCmd t;
  t.reason = static_cast<TuneResetReason>(a.get<std::size_t>("reason").value_or(0));
  t.pump = a.get<core::Pump>("pump");
  if (t.reason == TuneResetReason::bottle_swap && !r.has("pump"))
    r.error("pump", "is required for reason bottle_swap (which bottle?)");
  if (t.reason == TuneResetReason::refill && r.has("pump"))
    r.error("pump", "is not used with reason refill (a refill resets every pump)");
  return t;
}

Command build_profile(const Args& a, config::ObjectReader& r) {
  ProfileCmd p;
  p.action = static_cast<ProfileAction>(a.get<std::size_t>("action").value_or(0));
  const bool named = p.action == ProfileAction::show || p.action == ProfileAction::set;
  if (!named && r.has("name")) r.error("name", "is only used by actions show and set");
  if (p.action != ProfileAction::set && r.has("stage")) r.error("stage", "is only used by action set");
  if (named && !r.has("name")) r.error("name", "is required for actions show and set");
  if (const auto crop = a.get<std::size_t>("name")) {
    const auto name = crops::kCropNames[*crop];
    p.stage = crops::default_stage(name);
    if (const auto stage = a.get<std::size_t>("stage")) {
      p.stage = crops::find(name, crops::kStageNames[*stage]);
      if (p.stage == nullptr) {
        std::string stages;
        for (const auto& s : crops::kStages)
          if (s.crop == name) stages += (stages.empty() ? "" : ", ") + std::string(s.stage);
        r.error("stage", std::string(name) + " has the stages " + stages + ", not " +
                             std::string(crops::kStageNames[*stage]));
      }
    }
  }
  return p;
}

Command build_alerts_test(const Args& a, config::ObjectReader&) {
  return AlertsTestCmd{a.get<std::string>("channel")};
}

Command build_bottle(const Args& a, config::ObjectReader& r) {
  BottleCmd b;
  b.action = static_cast<BottleAction>(a.get<std::size_t>("action").value_or(0));
  b.pump = a.get<core::Pump>("pump").value_or(core::Pump::ph_up);
  b.size_ml = a.get<double>("ml").value_or(0);
  const bool list = b.action == BottleAction::list;
  if (list && r.has("pump")) r.error("pump", "is only used by actions set and refill");
  if (!list && !r.has("pump")) r.error("pump", "is required for actions set and refill (which bottle?)");
  if (b.action != BottleAction::set && r.has("ml")) r.error("ml", "is only used by action set");
  if (b.action == BottleAction::set && !r.has("ml")) r.error("ml", "is required for action set (the bottle's size)");
  return b;
}

// In the table's order (checked below); history is built from the request.
constexpr std::array<Row, ops::kCommands.size()> kRows{{
    {"status", plain<StatusCmd>},
    {"history", nullptr},
    {"dose", build_dose},
    {"pause", plain<PauseCmd>},
    {"resume", plain<ResumeCmd>},
    {"alarms", plain<AlarmsCmd>},
    {"ack", build_ack},
    {"set_band", build_set_band},
    {"calibrate", build_calibrate},
    {"reload", plain<ReloadCmd>},
    {"tune_reset", build_tune_reset},
    {"profile", build_profile},
    {"alerts", plain<AlertsCmd>},
    {"alerts_test", build_alerts_test},
    {"bottle", build_bottle},
    {"backup", plain<BackupCmd>},
}};
constexpr bool rows_follow_the_table() {
  for (std::size_t i = 0; i < kRows.size(); ++i)
    if (kRows[i].name != ops::kCommands[i].name) return false;
  return true;
}
static_assert(rows_follow_the_table(), "kRows must list ops::kCommands in order");
// The choice lists stand for these enums, in order.
static_assert(ops::detail::kSensors[static_cast<int>(CalSensor::tds)] == "tds");
static_assert(ops::detail::kCalActions[static_cast<int>(CalAction::clear)] == "clear");
static_assert(ops::detail::kTuneReasons[static_cast<int>(TuneResetReason::bottle_swap)] ==
              "bottle_swap");
static_assert(ops::detail::kProfileActions[static_cast<int>(ProfileAction::clear)] == "clear");
static_assert(ops::detail::kBottleActions[static_cast<int>(BottleAction::refill)] == "refill");

std::string command_list(bool remote) {
  std::string list;
  for (const auto& c : ops::kCommands)
    if (!remote || c.remote) list += (list.empty() ? "" : ", ") + std::string(c.name);
  return list;
}

}  // namespace

ParsedRequest parse_request(const json& request, std::int64_t now_ms, const Origin& origin) {
  if (!request.is_object()) return failure(nullptr, "bad_request", "request must be a JSON object");
  const json id = request.contains("id") ? request["id"] : json();
  const auto cmd_it = request.find("cmd");
  if (cmd_it == request.end()) return failure(id, "bad_request", "cmd: is required");
  if (!cmd_it->is_string())
    return failure(id, "bad_request",
                   std::string("cmd: must be a string, not ") + cmd_it->type_name());
  const auto& cmd = cmd_it->get_ref<const std::string&>();
  const ops::Command* row = ops::find(cmd);
  if (row == nullptr || (origin.remote && !row->remote))
    return failure(id, "unknown_command",
                   "unknown command \"" + json_text::printable(cmd, 32) + "\"" +
                       (row != nullptr ? " for a remote request" : "") + " (expected " +
                       command_list(origin.remote) + ")");
  const Builder build = kRows[static_cast<std::size_t>(row - ops::kCommands.data())].build;
  if (build == nullptr) {
    try {
      return {id, HistoryCmd{history::parse_history_query(request, now_ms)}, {}, {}};
    } catch (const std::invalid_argument& e) {
      return failure(id, "bad_request", e.what());
    }
  }

  // Read with the config reader so errors name the field ("ms: must be an
  // integer, not string") and unknown members are refused: a misspelt "ms"
  // must never fall back to some default dose.
  json args = request;
  args.erase("id");
  args.erase("cmd");
  config::Issues issues;
  config::ObjectReader reader(&args, "", issues);
  Args values(*row);
  for (const auto& f : row->fields) {
    if (reader.has(f.name))
      read_field(f, reader, origin, values);
    else if (f.required)
      reader.error(f.name, "is required");
  }
  Command command = build(values, reader);
  reader.finish();
  if (!issues.ok()) {
    std::string message;
    for (const auto& e : issues.errors()) message += (message.empty() ? "" : "; ") + e.str();
    return failure(id, "bad_request", message);
  }
  return {id, std::move(command), {}, {}};
}

}  // namespace hydro::app
