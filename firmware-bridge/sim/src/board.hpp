#pragma once
// The Arduino Mega 2560 inside simavr: loads the firmware ELF, wires UART0,
// the ADC inputs, the HC-SR04 pins and the relay pins to a BoardPeer. The
// only file that knows simavr.
#include <array>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>

#include "hydro/sim/board_peer.hpp"

struct avr_t;
struct avr_irq_t;

namespace hydro::sim {

inline constexpr std::uint32_t kClockHz = 16'000'000;

class Board {
 public:
  // Throws std::runtime_error when the ELF cannot be loaded.
  Board(const std::string& elf_path, bool relays_active_low, BoardPeer& peer);
  ~Board();
  Board(const Board&) = delete;
  Board& operator=(const Board&) = delete;

  // Runs the AVR until the monotonic cycle count reaches `cycle`. Returns
  // false if the core stopped (crashed or left the program).
  bool run_until(std::uint64_t cycle);
  [[nodiscard]] std::uint64_t cycles() const;
  [[nodiscard]] double time_s() const { return static_cast<double>(cycles()) / kClockHz; }

  // Pin reset (the Mega's DTR auto-reset and its reset button) or power cycle.
  void reset(ResetCause cause);

  // Bytes for the firmware's RX. They are fed one per character time at the
  // firmware's baud rate, only while its receiver is on and simavr's RX FIFO
  // has room.
  void queue_rx(const std::string& bytes);
  void drop_rx() { rx_queue_.clear(); }
  // Next cycle at which a queued byte is due (nullopt if none queued).
  [[nodiscard]] std::optional<std::uint64_t> next_rx_cycle() const;

 private:
  static void on_uart_out(avr_irq_t* irq, std::uint32_t value, void* param);
  static void on_uart_xon(avr_irq_t* irq, std::uint32_t value, void* param);
  static void on_uart_xoff(avr_irq_t* irq, std::uint32_t value, void* param);
  static void on_relay_port(avr_irq_t* irq, std::uint32_t value, void* param);
  static void on_relay_ddr(avr_irq_t* irq, std::uint32_t value, void* param);
  static void on_sonar_trigger(avr_irq_t* irq, std::uint32_t value, void* param);
  static void on_adc_trigger(avr_irq_t* irq, std::uint32_t value, void* param);
  static std::uint64_t echo_rise(avr_t* avr, std::uint64_t when, void* param);
  static std::uint64_t echo_fall(avr_t* avr, std::uint64_t when, void* param);
  static void core_reset_hook(avr_t* avr);

  void update_relays(std::uint8_t port, std::uint8_t ddr, double t_s);
  void after_core_reset();
  void feed_rx();
  [[nodiscard]] bool rx_enabled() const;
  [[nodiscard]] std::uint64_t rx_byte_cycles() const;

  avr_t* avr_ = nullptr;
  BoardPeer& peer_;
  bool active_low_;
  std::uint64_t cycle_base_ = 0;
  std::uint64_t last_cycle_ = 0;
  std::optional<ResetCause> pending_cause_;
  void (*core_reset_)(avr_t*) = nullptr;

  std::array<bool, 4> relays_{};
  bool trigger_high_ = false;
  std::uint64_t trigger_rise_cycle_ = 0;
  bool ping_busy_ = false;
  double echo_width_us_ = 0.0;

  std::deque<std::uint8_t> rx_queue_;
  std::uint64_t rx_next_cycle_ = 0;
  bool rx_xoff_ = false;
};

}  // namespace hydro::sim
