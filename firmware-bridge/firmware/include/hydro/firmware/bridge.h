// The firmware's whole behaviour (PROTOCOL.md): command execution, duplicate
// suppression, pulse timing and caps, the dosing interlock and the host-silence
// failsafe. No hardware access of its own: everything goes through Hal.
#pragma once

#include <stddef.h>
#include <stdint.h>

#include "hydro/firmware/hal.h"
#include "hydro/protocol/codec.h"

namespace hydro {
namespace firmware {

#ifndef HYDRO_FW_VERSION
#define HYDRO_FW_VERSION "1.0.0"
#endif
constexpr const char* kFirmware = "hydro-bridge/" HYDRO_FW_VERSION;
constexpr const char* kBoard = "mega2560";

struct Counters {
  uint32_t crc_errors = 0;  // frames whose CRC did not match
  uint32_t naks = 0;        // every NAK sent
  uint32_t duplicates = 0;  // repeated seq answered from the stored reply
  uint32_t long_lines = 0;  // lines discarded for exceeding max_line (NAK long)
};

class Bridge {
 public:
  // `active_low` is only reported in HELLO; Hal::relay_write handles it.
  Bridge(Hal& hal, bool active_low);

  // Call once at boot: all relays off, then the "! BOOT" event.
  void begin();
  // Call with every byte received from the host.
  void receive(char byte);
  // Call as often as possible: ends pulses, watches host silence, feeds the
  // watchdog.
  void poll();

  bool failsafe() const { return failsafe_; }
  const Counters& counters() const { return counters_; }
  bool relay_on(protocol::Channel channel) const;
  uint32_t remaining_ms(protocol::Channel channel) const;

 private:
  struct Pulse {
    bool on = false;
    uint32_t on_since_ms = 0;  // relay switched on (a restart keeps it)
    uint32_t start_ms = 0;     // the running PULSE command's start
    uint32_t duration_ms = 0;
  };
  void handle_line(const char* line, size_t size);
  void execute(const protocol::Frame& frame, protocol::Command command);
  void send_nak(const protocol::Frame& frame, protocol::Nak nak, const char* line, size_t size);
  void send_aux(size_t size);

  void do_hello(protocol::FrameWriter& reply);
  void do_read(protocol::FrameWriter& reply, uint8_t samples);
  void do_pulse(protocol::FrameWriter& reply, protocol::Channel channel, uint32_t ms);
  void do_status(protocol::FrameWriter& reply);
  bool any_dosing_on_except(protocol::Channel channel) const;

  uint16_t read_median(AnalogInput input, uint8_t samples);
  void wait_ms(uint32_t ms);
  void hold_off_pulse_ends(uint32_t within_ms);

  void stop_all(protocol::PulseEnd why);
  void end_pulse(protocol::Channel channel, protocol::PulseEnd why);
  void service_pulses();

  Hal& hal_;
  bool active_low_;
  protocol::ResetCause reset_cause_ = protocol::ResetCause::unknown;
  protocol::LineAssembler assembler_;
  Pulse pulses_[protocol::kChannelCount];
  bool failsafe_ = false;
  bool host_seen_ = false;
  uint32_t last_frame_ms_ = 0;
  uint16_t last_seq_ = 0;  // 0: none since boot or HELLO
  size_t last_reply_size_ = 0;
  Counters counters_;
  char reply_[protocol::kMaxFrame];
  char aux_[64];  // events and NAKs: must not clobber the stored reply_
};

}  // namespace firmware
}  // namespace hydro
