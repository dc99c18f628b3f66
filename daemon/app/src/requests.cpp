#include "hydro/app/requests.hpp"

#include "hydro/common/limits.hpp"

#include <limits>
#include <stdexcept>

namespace hydro::app {

using nlohmann::json;

namespace {

ParsedRequest failure(json id, std::string code, std::string message) {
  return {std::move(id), std::nullopt, std::move(code), std::move(message)};
}

// The command's own arguments, read with the config reader so errors name
// the field ("ms: must be an integer, not string") and unknown members are
// refused: a misspelt "ms" must never fall back to some default dose.
template <class Parse>
ParsedRequest with_args(const json& id, const json& request, Parse parse) {
  json args = request;
  args.erase("id");
  args.erase("cmd");
  config::Issues issues;
  config::ObjectReader reader(&args, "", issues);
  Command command = parse(reader);
  reader.finish();
  if (!issues.ok()) {
    std::string message;
    for (const auto& e : issues.errors()) message += (message.empty() ? "" : "; ") + e.str();
    return failure(id, "bad_request", message);
  }
  return {id, std::move(command), {}, {}};
}

template <class C>
ParsedRequest no_args(const json& id, const json& request) {
  return with_args(id, request, [](config::ObjectReader&) -> Command { return C{}; });
}

}  // namespace

ParsedRequest parse_request(const json& request, std::int64_t now_ms) {
  if (!request.is_object()) return failure(nullptr, "bad_request", "request must be a JSON object");
  const json id = request.contains("id") ? request["id"] : json();
  const auto cmd_it = request.find("cmd");
  if (cmd_it == request.end()) return failure(id, "bad_request", "cmd: is required");
  if (!cmd_it->is_string())
    return failure(id, "bad_request",
                   std::string("cmd: must be a string, not ") + cmd_it->type_name());
  const auto cmd = cmd_it->get<std::string>();

  if (cmd == "status") return no_args<StatusCmd>(id, request);
  if (cmd == "pause") return no_args<PauseCmd>(id, request);
  if (cmd == "resume") return no_args<ResumeCmd>(id, request);
  if (cmd == "alarms") return no_args<AlarmsCmd>(id, request);
  if (cmd == "reload") return no_args<ReloadCmd>(id, request);
  if (cmd == "history") {
    try {
      return {id, HistoryCmd{history::parse_history_query(request, now_ms)}, {}, {}};
    } catch (const std::invalid_argument& e) {
      return failure(id, "bad_request", e.what());
    }
  }
  if (cmd == "dose") {
    return with_args(id, request, [](config::ObjectReader& r) -> Command {
      DoseCmd dose;
      const auto pump = r.required_string("pump");
      if (auto p = core::pump_from_string(pump)) {
        dose.pump = *p;
      } else if (!pump.empty()) {
        r.error("pump", "must be one of ph_up, ph_down, ab_mix, water, got \"" + pump + "\"");
      }
      if (r.has("ms") == r.has("ml")) {
        r.error("ms", "exactly one of ms and ml is required");
        r.integer("ms", 0, 1, limits::kMaxManualDoseMs);  // marks the keys read
        r.number("ml", 0, 0, 1e6);
        return dose;
      }
      if (r.has("ms")) {
        if (auto ms = r.integer("ms", -1, 1, limits::kMaxManualDoseMs); ms > 0)
          dose.pulse_ms = static_cast<int>(ms);
      } else if (auto ml = r.optional_number("ml", 0, 1e6)) {
        if (*ml <= 0) r.error("ml", "must be greater than 0");
        dose.volume_ml = *ml;
      }
      return dose;
    });
  }
  if (cmd == "ack") {
    return with_args(id, request, [](config::ObjectReader& r) -> Command {
      if (!r.has("alarm_id")) r.error("alarm_id", "is required");
      return AckCmd{r.integer("alarm_id", 0, 1, std::numeric_limits<std::int64_t>::max())};
    });
  }
  if (cmd == "set_band") {
    return with_args(id, request, [](config::ObjectReader& r) -> Command {
      SetBandCmd band;
      band.change.ph_min = r.optional_number("ph_min", limits::kBandPhMin, limits::kBandPhMax);
      band.change.ph_max = r.optional_number("ph_max", limits::kBandPhMin, limits::kBandPhMax);
      band.change.tds_min_ppm = r.optional_number("tds_min_ppm", 0, limits::kBandTdsMaxPpm);
      band.change.tds_max_ppm = r.optional_number("tds_max_ppm", 0, limits::kBandTdsMaxPpm);
      if (!band.change.ph_min && !band.change.ph_max && !band.change.tds_min_ppm &&
          !band.change.tds_max_ppm && !r.has("ph_min") && !r.has("ph_max") &&
          !r.has("tds_min_ppm") && !r.has("tds_max_ppm"))
        r.error("ph_min", "at least one of ph_min, ph_max, tds_min_ppm, tds_max_ppm is required");
      return band;
    });
  }
  if (cmd == "calibrate") {
    return with_args(id, request, [](config::ObjectReader& r) -> Command {
      CalibrateCmd cal;
      if (!r.has("sensor")) r.error("sensor", "is required");
      if (!r.has("action")) r.error("action", "is required");
      cal.sensor = r.choice("sensor", "ph", {"ph", "tds"}) == "tds" ? CalSensor::tds : CalSensor::ph;
      const auto action = r.choice("action", "show", {"point", "show", "save", "clear"});
      cal.action = action == "point"  ? CalAction::point
                   : action == "save" ? CalAction::save
                   : action == "clear" ? CalAction::clear
                                       : CalAction::show;
      if (cal.action == CalAction::point) {
        if (!r.has("value")) r.error("value", "is required for action point");
        cal.value = cal.sensor == CalSensor::ph ? r.number("value", 0, 0, 14)
                                                : r.number("value", 0, 1, 5000);
      } else if (r.has("value")) {
        r.number("value", 0, -1e9, 1e9);
        r.error("value", "is only used by action point");
      }
      return cal;
    });
  }
  if (cmd == "tune_reset") {
    return with_args(id, request, [](config::ObjectReader& r) -> Command {
      TuneResetCmd t;
      const auto reason = r.choice("reason", "operator", {"operator", "refill", "bottle_swap"});
      t.reason = reason == "refill"        ? TuneResetReason::refill
                 : reason == "bottle_swap" ? TuneResetReason::bottle_swap
                                           : TuneResetReason::operator_request;
      if (r.has("pump")) {
        const auto pump = r.required_string("pump");
        const auto p = core::pump_from_string(pump);
        if (!p || !core::is_dosing_pump(*p))
          r.error("pump", "must be one of ph_up, ph_down, ab_mix, got \"" + pump + "\"");
        else
          t.pump = p;
      }
      if (t.reason == TuneResetReason::bottle_swap && !r.has("pump"))
        r.error("pump", "is required for reason bottle_swap (which bottle?)");
      if (t.reason == TuneResetReason::refill && r.has("pump"))
        r.error("pump", "is not used with reason refill (a refill resets every pump)");
      return t;
    });
  }
  return failure(id, "unknown_command",
                 "unknown command \"" + cmd +
                     "\" (expected status, history, dose, pause, resume, alarms, ack, set_band, "
                     "calibrate, reload or tune_reset)");
}

}  // namespace hydro::app
