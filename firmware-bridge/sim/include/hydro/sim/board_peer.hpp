#pragma once
// The seam between the simulated Mega and the plant, without simavr:
// mega-sim's Board calls it, and so does control-bench, which reads the plant
// the way the firmware does.
#include <array>
#include <cstdint>
#include <optional>

namespace hydro::sim {

enum class ResetCause : std::uint8_t { power, external, watchdog };
[[nodiscard]] const char* reset_cause_name(ResetCause cause);

// What the board asks of the world around it. Times are simulated seconds.
class BoardPeer {
 public:
  virtual void uart_tx(double t_s, std::uint8_t byte) = 0;
  // A byte handed to the firmware's UART receiver.
  virtual void uart_rx(double t_s, std::uint8_t byte) = 0;
  virtual void relays_changed(double t_s, const std::array<bool, 4>& on) = 0;
  virtual void board_reset(double t_s, ResetCause cause) = 0;
  // Millivolts on A0 (pH), A1 (TDS), A2 (temperature), one conversion each.
  virtual double analog_mv(double t_s, int channel) = 0;
  // Echo high time of one ping; nullopt = the sonar hears nothing.
  virtual std::optional<double> echo_us(double t_s) = 0;

 protected:
  ~BoardPeer() = default;
};

}  // namespace hydro::sim
