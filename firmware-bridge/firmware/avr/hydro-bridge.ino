// hydro-bridge for the Arduino Mega 2560: the Arduino-core side of Hal and
// the setup()/loop() glue. All behaviour lives in Bridge (src/bridge.cpp).
//
// HYDRO_RELAYS_ACTIVE_LOW=1 selects relay modules that switch on a LOW input
// (the common 4-channel opto-isolated boards).
// The Arduino core is not warning-clean under our flags, and cannot be
// included with -isystem (avr-gcc would wrap it in extern "C").
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wold-style-cast"
#pragma GCC diagnostic ignored "-Wnon-virtual-dtor"
#pragma GCC diagnostic ignored "-Wpedantic"
#pragma GCC diagnostic ignored "-Wconversion"
#pragma GCC diagnostic ignored "-Wsign-conversion"
#pragma GCC diagnostic ignored "-Wshadow"
#include <Arduino.h>
#pragma GCC diagnostic pop
#include <avr/wdt.h>

#include "hydro/firmware/bridge.h"
#include "pins.h"

#ifndef HYDRO_RELAYS_ACTIVE_LOW
#define HYDRO_RELAYS_ACTIVE_LOW 0
#endif

namespace {

using hydro::firmware::AnalogInput;
using hydro::protocol::Channel;
using hydro::protocol::ResetCause;
namespace pins = hydro::firmware::pins;

constexpr bool kActiveLow = HYDRO_RELAYS_ACTIVE_LOW != 0;

}  // namespace

// MCUSR as found at reset; .noinit so the C runtime does not zero it after
// early_init() captured it.
uint8_t g_reset_flags __attribute__((section(".noinit")));

// Runs in .init3, before the C runtime initialises RAM and long before
// setup(): relays get their "off" level in the output latch first and only
// then become outputs, so they never see an "on" level, whatever the module's
// polarity. It also clears MCUSR and stops a watchdog left running by a
// watchdog reset (it would otherwise fire again at 15 ms).
extern "C" void hydro_early_init() __attribute__((naked, used, section(".init3")));
extern "C" void hydro_early_init() {
  g_reset_flags = MCUSR;
  MCUSR = 0;
  wdt_disable();
  if (kActiveLow) {
    HYDRO_RELAY_PORT |= pins::kRelayMask;
  } else {
    HYDRO_RELAY_PORT &= static_cast<uint8_t>(~pins::kRelayMask);
  }
  HYDRO_RELAY_DDR |= pins::kRelayMask;
}

namespace {

class ArduinoHal final : public hydro::firmware::Hal {
 public:
  uint32_t millis() override { return ::millis(); }

  uint16_t analog_read(AnalogInput input) override {
    static const uint8_t kPins[] = {A0 + pins::kPh, A0 + pins::kTds, A0 + pins::kTemperature};
    return static_cast<uint16_t>(analogRead(kPins[static_cast<uint8_t>(input)]));
  }

  uint32_t sonar_echo_us(uint32_t timeout_us) override {
    digitalWrite(pins::kSonarTrigger, HIGH);
    delayMicroseconds(10);
    digitalWrite(pins::kSonarTrigger, LOW);
    return pulseIn(pins::kSonarEcho, HIGH, timeout_us);
  }

  void relay_write(Channel channel, bool on) override {
    const uint8_t mask = static_cast<uint8_t>(1U << pins::kRelayBit[static_cast<uint8_t>(channel)]);
    const uint8_t sreg = SREG;
    cli();
    if (on != kActiveLow) {
      HYDRO_RELAY_PORT |= mask;
    } else {
      HYDRO_RELAY_PORT &= static_cast<uint8_t>(~mask);
    }
    SREG = sreg;
  }

  void serial_write(const char* data, size_t size) override {
    Serial.write(reinterpret_cast<const uint8_t*>(data), size);
  }

  void watchdog_feed() override { wdt_reset(); }

  void force_reset() override {
    Serial.flush();
    wdt_enable(WDTO_15MS);
    for (;;) {
    }
  }

  ResetCause reset_cause() override {
    // Power-on also sets BORF on a slow supply ramp: POWER wins.
    if ((g_reset_flags & _BV(PORF)) != 0) return ResetCause::power;
    if ((g_reset_flags & _BV(WDRF)) != 0) return ResetCause::watchdog;
    if ((g_reset_flags & _BV(BORF)) != 0) return ResetCause::brown_out;
    if ((g_reset_flags & _BV(EXTRF)) != 0) return ResetCause::external;
    if ((g_reset_flags & _BV(JTRF)) != 0) return ResetCause::jtag;
    return ResetCause::unknown;
  }
};

ArduinoHal g_hal;
hydro::firmware::Bridge g_bridge(g_hal, kActiveLow);

}  // namespace

void setup() {
  wdt_enable(WDTO_1S);
  pinMode(pins::kSonarTrigger, OUTPUT);
  digitalWrite(pins::kSonarTrigger, LOW);
  pinMode(pins::kSonarEcho, INPUT);
  Serial.begin(115200);
  g_bridge.begin();
}

void loop() {
  // Bounded per pass so a stream of bytes cannot starve pulse timing.
  for (uint8_t budget = 0; budget < 64 && Serial.available() > 0; ++budget) {
    g_bridge.receive(static_cast<char>(Serial.read()));
  }
  g_bridge.poll();
}
