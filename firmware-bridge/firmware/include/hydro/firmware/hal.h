// The bridge's view of the board. The Mega 2560 implements it with the
// Arduino core (ArduinoHal in avr/hydro-bridge.ino); the host tests with a
// virtual clock (FakeHal in tests/firmware/bridge_rig.hpp).
#pragma once

#include <stddef.h>
#include <stdint.h>

#include "hydro/protocol/codec.h"

namespace hydro {
namespace firmware {

enum class AnalogInput : uint8_t { ph = 0, tds = 1, temperature = 2 };

class Hal {
 public:
  virtual uint32_t millis() = 0;
  // Raw 10-bit ADC count, 0..1023.
  virtual uint16_t analog_read(AnalogInput input) = 0;
  // One HC-SR04 ping: echo high time in microseconds, 0 when no echo came
  // within `timeout_us`. Must return within about timeout_us.
  virtual uint32_t sonar_echo_us(uint32_t timeout_us) = 0;
  // Logical state (true = pump runs); active-low wiring is the HAL's business.
  virtual void relay_write(protocol::Channel channel, bool on) = 0;
  virtual void serial_write(const char* data, size_t size) = 0;
  virtual void watchdog_feed() = 0;
  // Sends what is queued for the serial port, then reboots through the
  // watchdog. Does not return on the MCU.
  virtual void force_reset() = 0;
  virtual protocol::ResetCause reset_cause() = 0;

 protected:
  ~Hal() = default;
};

}  // namespace firmware
}  // namespace hydro
