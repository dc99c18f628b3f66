#pragma once
// The plant around the Mega: the reservoir model, its sensors and faults,
// the relays' bookkeeping (on-time, activations) and a log of events, plus
// the JSON control commands that read and change all of it. No simavr, no
// I/O: the board calls in with simulated times.
#include <array>
#include <cstdint>
#include <deque>
#include <functional>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "hydro/sim/board_peer.hpp"
#include "hydro/reservoir/reservoir.hpp"
#include "hydro/reservoir/sensors.hpp"

namespace hydro::sim {

struct PlantOptions {
  reservoir::ReservoirParams reservoir;
  reservoir::Strengths strengths;  // applied to `reservoir` by the Plant
  reservoir::SensorParams sensors;
  double ph = 6.0;
  double tds_ppm = 1000.0;
  double volume_l = 20.0;
  double temperature_c = 25.0;
  std::uint64_t seed = 1;
};

struct SensorFaults {
  bool ph_probe_disconnected = false;
  bool tds_probe_disconnected = false;
  bool sonar_no_echo = false;
};

class Plant final : public BoardPeer {
 public:
  explicit Plant(const PlantOptions& options);

  // Where the firmware's UART bytes go (the pty).
  std::function<void(std::uint8_t)> tx_sink;

  void advance(double t_s);
  // The model itself, for drivers that judge the truth (control-bench).
  [[nodiscard]] const reservoir::Reservoir& reservoir() const { return reservoir_; }

  // Handles {"cmd":"state"|"set"|"fault"|"events", ...}. Returns the reply
  // object; on bad input {"ok":false,"error":"..."} and nothing changes.
  [[nodiscard]] nlohmann::json control(const nlohmann::json& request, double t_s);
  [[nodiscard]] nlohmann::json state(double t_s);
  void log_event(double t_s, nlohmann::json event);

  // BoardPeer
  void uart_tx(double t_s, std::uint8_t byte) override;
  void uart_rx(double t_s, std::uint8_t byte) override;
  void relays_changed(double t_s, const std::array<bool, 4>& on) override;
  void board_reset(double t_s, ResetCause cause) override;
  double analog_mv(double t_s, int channel) override;
  std::optional<double> echo_us(double t_s) override;

 private:
  void set(const nlohmann::json& request);
  void fault(const nlohmann::json& request);
  [[nodiscard]] nlohmann::json events(const nlohmann::json& request) const;
  [[nodiscard]] double noiseless_mv(int channel) const;
  [[nodiscard]] double pin_mv_now(int channel) const;
  void refill_bottle(const nlohmann::json& request);
  void refill_tank(const nlohmann::json& request);
  [[nodiscard]] double worn_ph(double ph, double slope) const;
  [[nodiscard]] double ph_mv() const;
  [[nodiscard]] double tds_mv() const;
  void line_byte(double t_s, std::uint8_t byte, std::string& line, const char* kind);

  reservoir::Strengths strengths_;
  reservoir::Reservoir reservoir_;
  reservoir::SensorParams sensors_;
  reservoir::Noise noise_;
  struct Fill {
    double ph, tds_ppm, volume_l;
  };
  Fill start_;  // what refill_tank fills to by default
  SensorFaults sensor_faults_{};
  double now_s_ = 0.0;
  // Noise-free pin voltages at now_s_: the firmware's READ converts each input
  // several times at one instant of a virtual clock, and the probe pH is a
  // bisection. Cleared whenever the plant changes.
  mutable std::array<std::optional<double>, 3> pin_mv_{};

  std::array<bool, 4> relays_{};
  std::array<double, 4> relay_since_s_{};
  std::array<double, 4> on_time_s_{};
  std::array<std::uint64_t, 4> activations_{};
  std::uint64_t resets_ = 0;
  std::string last_reset_ = "power";

  std::string tx_line_;
  std::string rx_line_;
  std::deque<nlohmann::json> events_;
  std::uint64_t next_event_seq_ = 0;
};

}  // namespace hydro::sim
