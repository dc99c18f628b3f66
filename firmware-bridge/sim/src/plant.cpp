#include "hydro/sim/plant.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace hydro::sim {

using nlohmann::json;
using protocol::Channel;
using protocol::kChannels;

namespace {

constexpr std::size_t kMaxEvents = 20'000;
constexpr std::size_t kMaxLoggedLine = 512;

std::size_t index(Channel pump) { return static_cast<std::size_t>(pump); }

double number_field(const json& request, const char* key) {
  const auto& v = request.at(key);
  if (!v.is_number()) throw std::invalid_argument(std::string(key) + " must be a number");
  const double x = v.get<double>();
  if (!std::isfinite(x)) throw std::invalid_argument(std::string(key) + " must be finite");
  return x;
}

std::string string_field(const json& request, const char* key) {
  const auto& v = request.at(key);
  if (!v.is_string()) throw std::invalid_argument(std::string(key) + " must be a string");
  return v.get<std::string>();
}

bool choice(const json& request, const char* key, const char* fault_word) {
  const auto v = string_field(request, key);
  if (v == "ok") return false;
  if (v == fault_word) return true;
  throw std::invalid_argument(std::string(key) + " must be \"ok\" or \"" + fault_word + "\", got \"" + v + "\"");
}

json error(const std::string& message) { return json{{"ok", false}, {"error", message}}; }

Channel bottle_pump(const std::string& bottle) {
  for (const Channel pump : kChannels)
    if (pump != Channel::water && protocol::name(pump) == bottle) return pump;
  throw std::invalid_argument("bottle must be ph_up, ph_down or ab_mix, got \"" + bottle + "\"");
}

}  // namespace

Plant::Plant(const PlantOptions& options)
    : strengths_(options.strengths),
      reservoir_(reservoir::with_strengths(options.reservoir, options.strengths), options.ph, options.tds_ppm, options.volume_l),
      sensors_(options.sensors),
      noise_(options.seed),
      start_{options.ph, options.tds_ppm, options.volume_l} {
  reservoir_.set_temperature_c(options.temperature_c);
  // With the thermal model the pKa follow the temperature: --ph is the pH at it.
  if (options.reservoir.grow.thermal.enabled) reservoir_.set_ph(options.ph);
}

void Plant::advance(double t_s) {
  if (t_s <= now_s_) return;
  reservoir_.step(t_s - now_s_);
  now_s_ = t_s;
  pin_mv_ = {};
}

void Plant::log_event(double t_s, json event) {
  event["seq"] = next_event_seq_++;
  event["t_s"] = t_s;
  events_.push_back(std::move(event));
  if (events_.size() > kMaxEvents) events_.pop_front();
}

void Plant::line_byte(double t_s, std::uint8_t byte, std::string& line, const char* kind) {
  if (byte == '\n') {
    log_event(t_s, {{"kind", kind}, {"line", line}});
    line.clear();
  } else if (byte != '\r' && line.size() < kMaxLoggedLine) {
    // Keep the log valid UTF-8 JSON whatever the bytes were.
    line += byte >= 0x20 && byte < 0x7F ? static_cast<char>(byte) : '?';
  }
}

void Plant::uart_tx(double t_s, std::uint8_t byte) {
  if (tx_sink) tx_sink(byte);
  line_byte(t_s, byte, tx_line_, "tx");
}

void Plant::uart_rx(double t_s, std::uint8_t byte) { line_byte(t_s, byte, rx_line_, "rx"); }

void Plant::relays_changed(double t_s, const std::array<bool, 4>& on) {
  advance(t_s);
  for (const Channel pump : kChannels) {
    const std::size_t i = index(pump);
    if (on[i] == relays_[i]) continue;
    if (on[i]) {
      relay_since_s_[i] = t_s;
      ++activations_[i];
    } else {
      on_time_s_[i] += t_s - relay_since_s_[i];
    }
    relays_[i] = on[i];
    reservoir_.set_pump(pump, on[i]);
    log_event(t_s, {{"kind", "relay"}, {"relay", protocol::name(pump)}, {"on", on[i]}});
  }
}

void Plant::board_reset(double t_s, ResetCause cause) {
  ++resets_;
  last_reset_ = reset_cause_name(cause);
  tx_line_.clear();
  rx_line_.clear();
  log_event(t_s, {{"kind", "reset"}, {"cause", last_reset_}});
}

double Plant::noiseless_mv(int channel) const {
  auto& cached = pin_mv_[static_cast<std::size_t>(std::clamp(channel, 0, 2))];
  if (!cached) cached = pin_mv_now(channel);
  return *cached;
}

// A worn glass electrode swings less than Nernst about its zero point (pH
// 7); with the thermal model its swing also follows the absolute temperature.
double Plant::worn_ph(double ph, double slope) const {
  return 7.0 + (ph - 7.0) * sensors_.ph_slope_pct * slope / 100.0;
}

double Plant::ph_mv() const {
  const auto& grow = reservoir_.params().grow;
  const auto e = reservoir::probe_errors(grow.probe, reservoir_.time_s());
  const double nernst = grow.thermal.enabled ? reservoir::nernst_factor(reservoir_.temperature_c()) : 1.0;
  // ph_probe_mv(ph, offset) reads ph - offset: an error added to the reading is subtracted here.
  return reservoir::ph_probe_mv(worn_ph(reservoir_.probe_ph(), e.ph_slope * nernst),
                                sensors_.ph_offset - e.ph_offset - e.ph_spike);
}

double Plant::tds_mv() const {
  const auto& grow = reservoir_.params().grow;
  const double t_c = reservoir_.temperature_c();
  double seen_ppm = reservoir_.probe_tds_ppm() * reservoir::probe_errors(grow.probe, reservoir_.time_s()).tds_gain;
  // The SEN0244 formula compensates 2 %/degC; the solution's own coefficient differs.
  if (grow.thermal.enabled) seen_ppm *= (1.0 + grow.thermal.ec_per_c * (t_c - 25.0)) / (1.0 + 0.02 * (t_c - 25.0));
  return reservoir::tds_probe_mv(seen_ppm, t_c);
}

double Plant::pin_mv_now(int channel) const {
  switch (channel) {
    case 0:
      // An unplugged SEN0161 board drifts to its supply rail.
      return sensor_faults_.ph_probe_disconnected ? reservoir::kVccMv : ph_mv();
    case 1:
      // The SEN0244 board reads 0 V with its probe out.
      return sensor_faults_.tds_probe_disconnected ? 0.0 : tds_mv();
    default: return reservoir::temperature_mv(reservoir_.temperature_c(), sensors_);
  }
}

double Plant::analog_mv(double t_s, int channel) {
  advance(t_s);
  const double mv = noiseless_mv(channel);
  const bool railed = (channel == 0 && sensor_faults_.ph_probe_disconnected) ||
                      (channel == 1 && sensor_faults_.tds_probe_disconnected);
  if (railed) return mv;
  return std::clamp(mv + noise_.gaussian(sensors_.adc_noise_mv), 0.0, reservoir::kVccMv);
}

std::optional<double> Plant::echo_us(double t_s) {
  advance(t_s);
  if (sensor_faults_.sonar_no_echo) return std::nullopt;
  const auto echo = reservoir::sonar_echo_us(reservoir_.volume_l(), sensors_);
  if (!echo) return std::nullopt;
  return std::max(0.0, *echo + noise_.gaussian(sensors_.echo_noise_us));
}

json Plant::state(double t_s) {
  advance(t_s);
  json relays = json::object();
  json on_time = json::object();
  json activations = json::object();
  json delivered = json::object();
  json bottles = json::object();
  json bottle_ml = json::object();
  for (const Channel pump : kChannels) {
    const std::size_t i = index(pump);
    const std::string name(protocol::name(pump));
    relays[name] = relays_[i];
    on_time[name] = 1000.0 * (on_time_s_[i] + (relays_[i] ? t_s - relay_since_s_[i] : 0.0));
    activations[name] = activations_[i];
    delivered[name] = 1000.0 * reservoir_.delivered_l(pump);
    if (pump == Channel::water) continue;
    bottles[name] = reservoir_.bottle_dry(pump) ? "empty" : "ok";
    const auto left = reservoir_.bottle_ml(pump);
    bottle_ml[name] = left ? json(*left) : json(nullptr);
  }
  const auto echo = reservoir::sonar_echo_us(reservoir_.volume_l(), sensors_);
  return {
      {"ok", true},
      {"sim_time_s", t_s},
      {"ph", reservoir_.ph()},
      {"tds_ppm", reservoir_.tds_ppm()},
      {"volume_l", reservoir_.volume_l()},
      {"temperature_c", reservoir_.temperature_c()},
      {"probe", {{"ph", reservoir_.probe_ph()}, {"tds_ppm", reservoir_.probe_tds_ppm()}}},
      {"sensors",
       {{"ph_mv", noiseless_mv(0)},
        {"tds_mv", noiseless_mv(1)},
        {"temperature_mv", noiseless_mv(2)},
        {"echo_us", sensor_faults_.sonar_no_echo || !echo ? json(nullptr) : json(*echo)}}},
      {"relays", relays},
      {"on_time_ms", on_time},
      {"activations", activations},
      {"delivered_ml", delivered},
      {"overflow_l", reservoir_.overflow_l()},
      {"bottle_ml", bottle_ml},
      {"strengths",
       {{"buffer_scale", strengths_.buffer_scale},
        {"ph_up_strength", strengths_.ph_up_strength},
        {"ph_down_strength", strengths_.ph_down_strength},
        {"ab_strength", strengths_.ab_strength}}},
      {"faults",
       {{"ph_probe", sensor_faults_.ph_probe_disconnected ? "disconnected" : "ok"},
        {"tds_probe", sensor_faults_.tds_probe_disconnected ? "disconnected" : "ok"},
        {"sonar", sensor_faults_.sonar_no_echo ? "no_echo" : "ok"},
        {"supply", reservoir_.faults().supply_empty ? "empty" : "ok"},
        {"bottles", bottles}}},
      {"resets", resets_},
      {"last_reset", last_reset_},
  };
}

void Plant::set(const json& request) {
  // Apply to a copy so a bad field leaves everything as it was.
  reservoir::Reservoir next = reservoir_;
  double ph_offset = sensors_.ph_offset;
  for (const auto& [key, value] : request.items()) {
    if (key == "cmd") continue;
    if (key == "ph") {
      next.set_ph(number_field(request, "ph"));
    } else if (key == "tds_ppm") {
      next.set_tds_ppm(number_field(request, "tds_ppm"));
    } else if (key == "volume_l") {
      next.set_volume_l(number_field(request, "volume_l"));
    } else if (key == "temperature_c") {
      next.set_temperature_c(number_field(request, "temperature_c"));
    } else if (key == "ph_offset") {
      // A probe that drifts or is fouled: its reading moves, the water does not.
      ph_offset = number_field(request, "ph_offset");
      if (ph_offset < -7.0 || ph_offset > 7.0)
        throw std::invalid_argument("ph_offset must be within -7..7, got " + std::to_string(ph_offset));
    } else {
      throw std::invalid_argument("set: unknown key \"" + key +
                                  "\" (ph, tds_ppm, volume_l, temperature_c, ph_offset)");
    }
  }
  reservoir_ = std::move(next);
  sensors_.ph_offset = ph_offset;
  pin_mv_ = {};
}

void Plant::fault(const json& request) {
  SensorFaults sensors = sensor_faults_;
  reservoir::Faults plant = reservoir_.faults();
  const bool has_bottle = request.contains("bottle");
  if (has_bottle != request.contains("bottle_state"))
    throw std::invalid_argument("fault: \"bottle\" and \"bottle_state\" go together");
  for (const auto& [key, value] : request.items()) {
    if (key == "cmd" || key == "bottle" || key == "bottle_state") continue;
    if (key == "ph_probe") {
      sensors.ph_probe_disconnected = choice(request, "ph_probe", "disconnected");
    } else if (key == "tds_probe") {
      sensors.tds_probe_disconnected = choice(request, "tds_probe", "disconnected");
    } else if (key == "sonar") {
      sensors.sonar_no_echo = choice(request, "sonar", "no_echo");
    } else if (key == "supply") {
      plant.supply_empty = choice(request, "supply", "empty");
    } else {
      throw std::invalid_argument("fault: unknown key \"" + key +
                                  "\" (ph_probe, tds_probe, sonar, supply, bottle + bottle_state)");
    }
  }
  if (has_bottle) {
    const Channel pump = bottle_pump(string_field(request, "bottle"));
    plant.bottle_empty[index(pump)] = choice(request, "bottle_state", "empty");
  }
  sensor_faults_ = sensors;
  reservoir_.set_faults(plant);
  pin_mv_ = {};
}

void Plant::refill_bottle(const json& request) {
  if (!request.contains("bottle")) throw std::invalid_argument("refill_bottle needs \"bottle\"");
  std::optional<double> ml;
  for (const auto& [key, value] : request.items()) {
    if (key == "cmd" || key == "bottle") continue;
    if (key != "ml") throw std::invalid_argument("refill_bottle: unknown key \"" + key + "\" (bottle, ml)");
    ml = number_field(request, "ml");
  }
  const Channel pump = bottle_pump(string_field(request, "bottle"));
  // Without "ml": back to the size the bottle started with (--bottle-ml).
  reservoir_.refill_bottle(pump, ml ? ml : reservoir_.params().grow.bottle_ml[index(pump)]);
}

void Plant::refill_tank(const json& request) {
  auto fill = start_;
  for (const auto& [key, value] : request.items()) {
    if (key == "cmd") continue;
    if (key == "ph") fill.ph = number_field(request, "ph");
    else if (key == "tds_ppm") fill.tds_ppm = number_field(request, "tds_ppm");
    else if (key == "volume_l") fill.volume_l = number_field(request, "volume_l");
    else throw std::invalid_argument("refill_tank: unknown key \"" + key + "\" (ph, tds_ppm, volume_l)");
  }
  reservoir_.refill(fill.ph, fill.tds_ppm, fill.volume_l);
  pin_mv_ = {};
}

json Plant::events(const json& request) const {
  std::uint64_t since = 0;
  for (const auto& [key, value] : request.items()) {
    if (key == "cmd") continue;
    if (key != "since") throw std::invalid_argument("events: unknown key \"" + key + "\" (since)");
    if (!value.is_number_unsigned()) throw std::invalid_argument("since must be an unsigned integer");
    since = value.get<std::uint64_t>();
  }
  json list = json::array();
  for (const auto& e : events_)
    if (e["seq"].get<std::uint64_t>() >= since) list.push_back(e);
  return {{"ok", true}, {"events", list}, {"next", next_event_seq_}};
}

json Plant::control(const json& request, double t_s) {
  try {
    advance(t_s);
    const auto cmd = string_field(request, "cmd");
    if (cmd == "state") {
      if (request.size() != 1) return error("state takes no arguments");
      return state(t_s);
    }
    if (cmd == "set") {
      set(request);
      return state(t_s);
    }
    if (cmd == "fault") {
      fault(request);
      return state(t_s);
    }
    if (cmd == "refill_bottle") {
      refill_bottle(request);
      return state(t_s);
    }
    if (cmd == "refill_tank") {
      refill_tank(request);
      return state(t_s);
    }
    if (cmd == "events") return events(request);
    return error("unknown cmd \"" + cmd +
                 "\" (state, set, fault, refill_bottle, refill_tank, events, wait, reset, quit)");
  } catch (const json::exception& e) {
    return error(std::string("bad request: ") + e.what());
  } catch (const std::invalid_argument& e) {
    return error(e.what());
  }
}

}  // namespace hydro::sim
