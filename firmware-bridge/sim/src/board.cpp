#include "board.hpp"

#include <sim_avr.h>
#include <sim_elf.h>
#include <sim_irq.h>
#include <sim_io.h>
#include <sim_cycle_timers.h>
#include <avr_adc.h>
#include <avr_ioport.h>
#include <avr_uart.h>

#include <cstdarg>
#include <cstdio>
#include <stdexcept>

namespace hydro::sim {

namespace {

// ATmega2560 data-space addresses (iom2560.h: I/O address + 0x20).
constexpr avr_io_addr_t kDdrC = 0x27;
constexpr avr_io_addr_t kPortC = 0x28;
constexpr avr_io_addr_t kMcusr = 0x54;
constexpr avr_io_addr_t kUcsr0a = 0xC0;
constexpr avr_io_addr_t kUcsr0b = 0xC1;
constexpr avr_io_addr_t kUbrr0l = 0xC4;
constexpr avr_io_addr_t kUbrr0h = 0xC5;
constexpr std::uint8_t kPorf = 1U << 0;
constexpr std::uint8_t kExtrf = 1U << 1;
constexpr std::uint8_t kRxen0 = 1U << 4;
constexpr std::uint8_t kU2x0 = 1U << 1;

// firmware-bridge/firmware/avr/pins.h: relays D30..D33 = PC7..PC4 in
// protocol channel order (ph_up, ph_down, ab_mix, water); HC-SR04 trigger
// D22 = PA0, echo D23 = PA1; A0 pH, A1 TDS, A2 temperature.
constexpr std::array<int, 4> kRelayBit = {7, 6, 5, 4};
constexpr int kTriggerBit = 0;
constexpr int kEchoBit = 1;
// The HC-SR04 sends its 40 kHz burst before raising echo.
constexpr double kEchoDelayUs = 250.0;
// It needs a trigger pulse of 10 us; accept the Arduino's slightly shorter
// or longer ones.
constexpr double kMinTriggerUs = 9.0;
// simavr 1.6 times a UART byte as 11 bits.
constexpr std::uint64_t kBitsPerByte = 11;

Board* g_board = nullptr;  // simavr's core reset hook carries no user pointer

void log_to_stderr(avr_t*, const int level, const char* format, va_list args) {
  if (level <= LOG_WARNING) std::vfprintf(stderr, format, args);
}

void no_sleep(avr_t*, avr_cycle_count_t) {
  // mega-sim paces the core itself; simavr's default would usleep() here.
}

}  // namespace

Board::Board(const std::string& elf_path, bool relays_active_low, BoardPeer& peer)
    : peer_(peer), active_low_(relays_active_low) {
  if (g_board != nullptr) throw std::logic_error("only one Board per process");
  avr_global_logger_set(log_to_stderr);
  elf_firmware_t firmware{};
  if (elf_read_firmware(elf_path.c_str(), &firmware) != 0)
    throw std::runtime_error("cannot read firmware ELF " + elf_path);
  // Arduino ELFs carry no .mmcu section: name the part and its supply.
  avr_ = avr_make_mcu_by_name("atmega2560");
  if (avr_ == nullptr) throw std::runtime_error("simavr does not know atmega2560");
  avr_init(avr_);
  avr_load_firmware(avr_, &firmware);
  avr_->frequency = kClockHz;
  avr_->vcc = 5000;
  avr_->avcc = 5000;
  avr_->aref = 5000;
  avr_->sleep = no_sleep;
  g_board = this;
  core_reset_ = avr_->reset;
  avr_->reset = core_reset_hook;

  avr_irq_register_notify(avr_io_getirq(avr_, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), on_uart_out, this);
  avr_irq_register_notify(avr_io_getirq(avr_, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON), on_uart_xon, this);
  avr_irq_register_notify(avr_io_getirq(avr_, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF), on_uart_xoff, this);
  // Our UART peer is a pty, not simavr's stdio console.
  std::uint32_t flags = 0;
  avr_ioctl(avr_, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
  flags &= ~static_cast<std::uint32_t>(AVR_UART_FLAG_STDIO);
  avr_ioctl(avr_, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);

  avr_irq_register_notify(avr_io_getirq(avr_, AVR_IOCTL_IOPORT_GETIRQ('C'), IOPORT_IRQ_REG_PORT), on_relay_port,
                          this);
  avr_irq_register_notify(avr_io_getirq(avr_, AVR_IOCTL_IOPORT_GETIRQ('C'), IOPORT_IRQ_DIRECTION_ALL),
                          on_relay_ddr, this);
  avr_irq_register_notify(avr_io_getirq(avr_, AVR_IOCTL_IOPORT_GETIRQ('A'), kTriggerBit), on_sonar_trigger, this);
  avr_irq_register_notify(avr_io_getirq(avr_, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_OUT_TRIGGER), on_adc_trigger, this);

  reset(ResetCause::power);
}

Board::~Board() {
  avr_terminate(avr_);
  g_board = nullptr;
}

std::uint64_t Board::cycles() const { return cycle_base_ + avr_->cycle; }

bool Board::run_until(std::uint64_t cycle) {
  while (cycles() < cycle) {
    if (!rx_queue_.empty() && cycles() >= rx_next_cycle_) feed_rx();
    const int state = avr_run(avr_);
    if (state == cpu_Done || state == cpu_Crashed) return false;
    // simavr restarts its cycle counter on a reset; our clock does not.
    if (avr_->cycle < last_cycle_) cycle_base_ += last_cycle_;
    last_cycle_ = avr_->cycle;
  }
  return true;
}

void Board::reset(ResetCause cause) {
  pending_cause_ = cause;
  avr_reset(avr_);
  if (avr_->cycle < last_cycle_) cycle_base_ += last_cycle_;
  last_cycle_ = avr_->cycle;
  // avr_reset clears MCUSR; set the flag this kind of reset leaves.
  avr_->data[kMcusr] = cause == ResetCause::power ? kPorf : kExtrf;
}

void Board::core_reset_hook(avr_t* avr) {
  Board* self = g_board;
  self->core_reset_(avr);
  self->after_core_reset();
}

void Board::after_core_reset() {
  // Runs inside avr_reset for every reset, the watchdog's included: I/O
  // registers are cleared (relays float, i.e. off) and simavr has dropped
  // every cycle timer, our pending echo among them.
  const ResetCause cause = pending_cause_.value_or(ResetCause::watchdog);
  pending_cause_.reset();
  const double now = static_cast<double>(cycle_base_ + last_cycle_) / kClockHz;
  update_relays(0, 0, now);
  ping_busy_ = false;
  trigger_high_ = false;
  avr_raise_irq(avr_io_getirq(avr_, AVR_IOCTL_IOPORT_GETIRQ('A'), kEchoBit), 0);
  rx_xoff_ = false;
  peer_.board_reset(now, cause);
}

void Board::on_uart_out(avr_irq_t*, std::uint32_t value, void* param) {
  auto* self = static_cast<Board*>(param);
  self->peer_.uart_tx(self->time_s(), static_cast<std::uint8_t>(value));
}

void Board::on_uart_xon(avr_irq_t*, std::uint32_t, void* param) { static_cast<Board*>(param)->rx_xoff_ = false; }

void Board::on_uart_xoff(avr_irq_t*, std::uint32_t, void* param) { static_cast<Board*>(param)->rx_xoff_ = true; }

bool Board::rx_enabled() const { return (avr_->data[kUcsr0b] & kRxen0) != 0; }

std::uint64_t Board::rx_byte_cycles() const {
  // The firmware's own baud rate: UBRR0 and the U2X0 double-speed bit.
  const unsigned ubrr = static_cast<unsigned>(avr_->data[kUbrr0h] & 0x0F) << 8 | avr_->data[kUbrr0l];
  const std::uint64_t divisor = (avr_->data[kUcsr0a] & kU2x0) != 0 ? 8 : 16;
  return divisor * (ubrr + 1) * kBitsPerByte;
}

std::optional<std::uint64_t> Board::next_rx_cycle() const {
  if (rx_queue_.empty()) return std::nullopt;
  return rx_next_cycle_;
}

void Board::queue_rx(const std::string& bytes) {
  if (rx_queue_.empty() && rx_next_cycle_ < cycles()) rx_next_cycle_ = cycles();
  rx_queue_.insert(rx_queue_.end(), bytes.begin(), bytes.end());
}

void Board::feed_rx() {
  // Until the firmware turns its receiver on, bytes wait (a real UART would
  // lose them; the host's retransmission covers that on hardware).
  if (!rx_enabled() || rx_xoff_) {
    rx_next_cycle_ = cycles() + rx_byte_cycles();
    return;
  }
  const std::uint8_t byte = rx_queue_.front();
  rx_queue_.pop_front();
  avr_raise_irq(avr_io_getirq(avr_, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT), byte);
  peer_.uart_rx(time_s(), byte);
  rx_next_cycle_ = cycles() + rx_byte_cycles();
}

void Board::on_relay_port(avr_irq_t*, std::uint32_t value, void* param) {
  auto* self = static_cast<Board*>(param);
  self->update_relays(static_cast<std::uint8_t>(value), self->avr_->data[kDdrC], self->time_s());
}

void Board::on_relay_ddr(avr_irq_t*, std::uint32_t value, void* param) {
  // Raised before simavr stores the new DDR: take it from the IRQ value.
  auto* self = static_cast<Board*>(param);
  self->update_relays(self->avr_->data[kPortC], static_cast<std::uint8_t>(value), self->time_s());
}

void Board::update_relays(std::uint8_t port, std::uint8_t ddr, double t_s) {
  // A relay input left floating (pin not an output) keeps the relay off on
  // both kinds of module; an output drives it on at the module's active level.
  std::array<bool, 4> now{};
  for (std::size_t i = 0; i < now.size(); ++i) {
    const auto mask = static_cast<std::uint8_t>(1U << kRelayBit[i]);
    const bool high = (port & mask) != 0;
    now[i] = (ddr & mask) != 0 && high != active_low_;
  }
  if (now == relays_) return;  // simavr re-raises on every port write
  relays_ = now;
  peer_.relays_changed(t_s, relays_);
}

void Board::on_sonar_trigger(avr_irq_t*, std::uint32_t value, void* param) {
  auto* self = static_cast<Board*>(param);
  const bool high = value != 0;
  if (high == self->trigger_high_) return;
  self->trigger_high_ = high;
  if (high) {
    self->trigger_rise_cycle_ = self->cycles();
    return;
  }
  const double width_us = static_cast<double>(self->cycles() - self->trigger_rise_cycle_) * 1e6 / kClockHz;
  if (width_us < kMinTriggerUs || self->ping_busy_) return;
  const auto echo = self->peer_.echo_us(self->time_s());
  self->echo_width_us_ = echo.value_or(38'000.0);  // no echo: the module times out after ~38 ms
  self->ping_busy_ = true;
  avr_cycle_timer_register_usec(self->avr_, static_cast<std::uint32_t>(kEchoDelayUs), echo_rise, self);
}

std::uint64_t Board::echo_rise(avr_t* avr, std::uint64_t, void* param) {
  auto* self = static_cast<Board*>(param);
  avr_raise_irq(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('A'), kEchoBit), 1);
  // Cycle-exact width: the microsecond variant would round to whole us.
  const auto cycles = static_cast<avr_cycle_count_t>(self->echo_width_us_ * kClockHz / 1e6 + 0.5);
  avr_cycle_timer_register(avr, cycles, echo_fall, self);
  return 0;
}

std::uint64_t Board::echo_fall(avr_t* avr, std::uint64_t, void* param) {
  auto* self = static_cast<Board*>(param);
  avr_raise_irq(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('A'), kEchoBit), 0);
  self->ping_busy_ = false;
  return 0;
}

void Board::on_adc_trigger(avr_irq_t*, std::uint32_t, void* param) {
  // The conversion samples its input when it completes; set all three inputs
  // now, each with a fresh noise draw.
  auto* self = static_cast<Board*>(param);
  const double now = self->time_s();
  for (int ch = 0; ch < 3; ++ch) {
    const double mv = self->peer_.analog_mv(now, ch);
    avr_raise_irq(avr_io_getirq(self->avr_, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0 + ch),
                  static_cast<std::uint32_t>(mv + 0.5));
  }
}

}  // namespace hydro::sim
