// Pin map of the Mega 2560 bridge (README.md has the wiring table).
#pragma once

#include <avr/io.h>
#include <stdint.h>

namespace hydro {
namespace firmware {
namespace pins {

// Analog inputs, AVCC (5 V) reference: A0 pH (SEN0161), A1 TDS (SEN0244),
// A2 optional analog temperature sensor.
constexpr uint8_t kPh = 0;           // A0
constexpr uint8_t kTds = 1;          // A1
constexpr uint8_t kTemperature = 2;  // A2

// HC-SR04 ultrasonic level sensor.
constexpr uint8_t kSonarTrigger = 22;  // D22 = PA0
constexpr uint8_t kSonarEcho = 23;     // D23 = PA1

// Relays D30..D33 all sit on port C (PC7..PC4), so the boot code can set
// their level with two register writes, before anything else runs.
// Index = protocol channel: ph_up, ph_down, ab_mix, water.
constexpr uint8_t kRelayBit[4] = {7, 6, 5, 4};  // D30, D31, D32, D33
constexpr uint8_t kRelayMask = (1U << 7) | (1U << 6) | (1U << 5) | (1U << 4);
#define HYDRO_RELAY_PORT PORTC
#define HYDRO_RELAY_DDR DDRC

}  // namespace pins
}  // namespace firmware
}  // namespace hydro
