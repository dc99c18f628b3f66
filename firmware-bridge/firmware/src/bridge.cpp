#include "hydro/firmware/bridge.h"

namespace hydro {
namespace firmware {

using protocol::Channel;
using protocol::Command;
using protocol::Err;
using protocol::Event;
using protocol::Field;
using protocol::Frame;
using protocol::FrameWriter;
using protocol::Nak;
using protocol::PulseEnd;
using protocol::Reply;
namespace limits = protocol::limits;

namespace {

constexpr uint8_t kMaxSamples = static_cast<uint8_t>(limits::read_samples_max);
constexpr uint8_t kPings = static_cast<uint8_t>(limits::sonar_pings);
// HC-SR04: start pings at least this far apart so a late echo of the previous
// one is not taken for the next.
constexpr uint32_t kPingPeriodMs = 30;
// A ping blocks for up to the sonar timeout; no pulse may end meanwhile.
constexpr uint32_t kPingBlockMs = limits::sonar_timeout_us / 1000U + 1U;

static_assert(limits::read_samples_default >= limits::read_samples_min &&
                  limits::read_samples_default <= limits::read_samples_max,
              "READ default sample count out of its own range");

Channel channel_at(uint8_t index) { return static_cast<Channel>(index); }

// Insertion sort: n <= 15, no library on the MCU.
template <typename T>
void sort_small(T* values, uint8_t count) {
  for (uint8_t i = 1; i < count; ++i) {
    const T value = values[i];
    uint8_t j = i;
    while (j > 0 && values[j - 1] > value) {
      values[j] = values[j - 1];
      --j;
    }
    values[j] = value;
  }
}

bool at_rail(uint16_t count) {
  return count <= limits::adc_rail_margin || count >= limits::adc_max - limits::adc_rail_margin;
}

}  // namespace

Bridge::Bridge(Hal& hal, bool active_low) : hal_(hal), active_low_(active_low) {}

void Bridge::begin() {
  for (uint8_t i = 0; i < protocol::kChannelCount; ++i) {
    hal_.relay_write(channel_at(i), false);
    pulses_[i] = Pulse{};
  }
  reset_cause_ = hal_.reset_cause();
  FrameWriter event(aux_, sizeof aux_);
  event.begin_event()
      .word(Event::boot)
      .text(Field::fw, kFirmware)
      .number(Field::proto, limits::protocol_version)
      .text(Field::reset, protocol::name(reset_cause_));
  send_aux(event.finish());
  hal_.watchdog_feed();
}

bool Bridge::relay_on(Channel channel) const {
  return pulses_[static_cast<uint8_t>(channel)].on;
}

uint32_t Bridge::remaining_ms(Channel channel) const {
  const Pulse& pulse = pulses_[static_cast<uint8_t>(channel)];
  if (!pulse.on) return 0;
  const uint32_t elapsed = hal_.millis() - pulse.start_ms;
  // Still on but due: 1, so that 0 keeps meaning "off".
  return elapsed < pulse.duration_ms ? pulse.duration_ms - elapsed : 1U;
}

void Bridge::receive(char byte) {
  switch (assembler_.feed(byte)) {
    case protocol::LineAssembler::Result::pending:
      return;
    case protocol::LineAssembler::Result::too_long:
      ++counters_.long_lines;
      send_nak(Frame{}, Nak::too_long, nullptr, 0);
      return;
    case protocol::LineAssembler::Result::line:
      handle_line(assembler_.data(), assembler_.size());
      return;
  }
}

void Bridge::poll() {
  service_pulses();
  if (host_seen_ && !failsafe_ && hal_.millis() - last_frame_ms_ >= limits::host_timeout_ms) {
    failsafe_ = true;
    stop_all(PulseEnd::failsafe);
    FrameWriter event(aux_, sizeof aux_);
    event.begin_event().word(Event::failsafe).text(Field::reason, protocol::name(protocol::FailsafeReason::host_timeout));
    send_aux(event.finish());
  }
  hal_.watchdog_feed();
}

void Bridge::handle_line(const char* line, size_t size) {
  Frame frame;
  switch (protocol::parse_frame(line, size, frame)) {
    case protocol::ParseStatus::bad_crc:
      ++counters_.crc_errors;
      send_nak(frame, Nak::crc, line, size);
      return;
    case protocol::ParseStatus::bad_syntax:
      send_nak(frame, Nak::syntax, nullptr, 0);
      return;
    case protocol::ParseStatus::ok:
      break;
  }
  if (frame.kind != protocol::FrameKind::numbered) {
    send_nak(frame, Nak::syntax, nullptr, 0);
    return;
  }
  Command command;
  if (!protocol::find_command(frame.word, command)) {
    send_nak(frame, Nak::unknown, nullptr, 0);
    return;
  }
  host_seen_ = true;
  last_frame_ms_ = hal_.millis();

  uint32_t number = 0;
  const bool args_ok =
      frame.argc >= protocol::min_args(command) && frame.argc <= protocol::max_args(command) &&
      (command != Command::read || frame.argc == 0 || protocol::parse_u32(frame.args[0], number)) &&
      (command != Command::pulse || protocol::parse_u32(frame.args[1], number));
  if (!args_ok) {
    send_nak(frame, Nak::args, nullptr, 0);
    return;
  }
  if (command != Command::hello && frame.seq == last_seq_ && last_reply_size_ > 0) {
    ++counters_.duplicates;
    hal_.serial_write(reply_, last_reply_size_);
    return;
  }
  execute(frame, command);
}

void Bridge::execute(const Frame& frame, Command command) {
  service_pulses();  // so STATUS and the interlock see pulses that are due
  FrameWriter reply(reply_, sizeof reply_);
  reply.begin(frame.seq);
  switch (command) {
    case Command::hello:
      do_hello(reply);
      break;
    case Command::read: {
      uint32_t samples = limits::read_samples_default;
      if (frame.argc == 1) protocol::parse_u32(frame.args[0], samples);
      if (samples < limits::read_samples_min || samples > limits::read_samples_max) {
        reply.word(Reply::err).word(Command::read).word(Err::range)
            .number(Field::min, limits::read_samples_min)
            .number(Field::max, limits::read_samples_max);
      } else {
        do_read(reply, static_cast<uint8_t>(samples));
      }
      break;
    }
    case Command::pulse: {
      Channel channel;
      uint32_t ms = 0;
      protocol::parse_u32(frame.args[1], ms);
      if (!protocol::find_channel(frame.args[0], channel)) {
        reply.word(Reply::err).word(Command::pulse).word(Err::channel);
      } else {
        do_pulse(reply, channel, ms);
      }
      break;
    }
    case Command::stop:
      stop_all(PulseEnd::stop);
      reply.word(Reply::ok).word(Command::stop);
      break;
    case Command::status:
      do_status(reply);
      break;
    case Command::clear:
      failsafe_ = false;
      reply.word(Reply::ok).word(Command::clear);
      break;
    case Command::ping:
      reply.word(Reply::ok).word(Command::ping).number(Field::up_ms, hal_.millis());
      break;
    case Command::reset:
      stop_all(PulseEnd::stop);
      reply.word(Reply::ok).word(Command::reset);
      break;
  }
  const size_t size = reply.finish();
  last_seq_ = frame.seq;
  last_reply_size_ = size;
  hal_.serial_write(reply_, size);
  if (command == Command::reset) hal_.force_reset();
}

void Bridge::do_hello(FrameWriter& reply) {
  using protocol::Relays;
  reply.word(Reply::ok).word(Command::hello).text(Field::fw, kFirmware)
      .number(Field::proto, limits::protocol_version).text(Field::board, kBoard);
  for (uint8_t i = 0; i < protocol::kChannelCount; ++i) {
    reply.number(protocol::max_field(channel_at(i)), protocol::max_pulse_ms(channel_at(i)));
  }
  reply.number(Field::timeout, limits::host_timeout_ms)
      .text(Field::reset, protocol::name(reset_cause_))
      .text(Field::relays, protocol::name(active_low_ ? Relays::low : Relays::high));
}

void Bridge::do_read(FrameWriter& reply, uint8_t samples) {
  static const Field kKeys[] = {Field::ph, Field::tds, Field::temp};
  reply.word(Reply::ok).word(Command::read);
  for (uint8_t input = 0; input < 3; ++input) {
    const uint16_t median = read_median(static_cast<AnalogInput>(input), samples);
    if (at_rail(median)) {
      reply.na(kKeys[input]);
    } else {
      reply.number(kKeys[input], median);
    }
  }

  uint32_t echoes[kPings];
  uint8_t valid = 0;
  for (uint8_t ping = 0; ping < kPings; ++ping) {
    hold_off_pulse_ends(kPingBlockMs);
    const uint32_t start_ms = hal_.millis();
    const uint32_t echo_us = hal_.sonar_echo_us(limits::sonar_timeout_us);
    if (echo_us > 0 && echo_us <= limits::sonar_timeout_us) echoes[valid++] = echo_us;
    // A ping may overrun the period (pulseIn's timeout plus interrupts): the
    // subtraction must not wrap into a 49-day wait.
    const uint32_t took_ms = hal_.millis() - start_ms;
    if (ping + 1 < kPings && took_ms < kPingPeriodMs) wait_ms(kPingPeriodMs - took_ms);
  }
  // A majority must have echoed; one stray echo is not a level.
  if (valid * 2 > kPings) {
    sort_small(echoes, valid);
    reply.number(Field::echo_us, echoes[(valid - 1) / 2]);
  } else {
    reply.na(Field::echo_us);
  }
  reply.number(Field::samples, samples);
}

void Bridge::do_pulse(FrameWriter& reply, Channel channel, uint32_t ms) {
  Pulse& pulse = pulses_[static_cast<uint8_t>(channel)];
  const uint32_t now = hal_.millis();
  // The cap bounds the relay's continuous on-time: a restart may only add
  // what the running pulse has not used of it.
  const uint32_t on_ms = pulse.on ? now - pulse.on_since_ms : 0U;
  const uint32_t cap = protocol::max_pulse_ms(channel);
  const uint32_t allowed = on_ms < cap ? cap - on_ms : 0U;
  bool refused = true;
  Err err = Err::range;
  if (ms < 1) {
    err = Err::range;
  } else if (ms > allowed) {
    err = Err::cap;
  } else if (failsafe_) {
    err = Err::failsafe;
  } else if (protocol::is_dosing(channel) && any_dosing_on_except(channel)) {
    err = Err::busy;
  } else {
    refused = false;
  }
  if (refused) {
    reply.word(Reply::err).word(Command::pulse).word(err).text(Field::channel, protocol::name(channel));
    if (err == Err::cap) reply.number(Field::max, allowed);
    return;
  }
  if (!pulse.on) pulse.on_since_ms = now;
  pulse.on = true;
  pulse.start_ms = now;
  pulse.duration_ms = ms;
  hal_.relay_write(channel, true);
  reply.word(Reply::ok).word(Command::pulse).text(Field::channel, protocol::name(channel)).number(Field::ms, ms);
}

void Bridge::do_status(FrameWriter& reply) {
  reply.word(Reply::ok).word(Command::status);
  for (uint8_t i = 0; i < protocol::kChannelCount; ++i) {
    reply.number(protocol::name(channel_at(i)), remaining_ms(channel_at(i)));
  }
  reply.number(Field::failsafe, failsafe_ ? 1U : 0U)
      .number(Field::crc_err, counters_.crc_errors)
      .number(Field::nak, counters_.naks)
      .number(Field::dup, counters_.duplicates)
      .number(Field::long_lines, counters_.long_lines)
      .number(Field::up_ms, hal_.millis());
}

bool Bridge::any_dosing_on_except(Channel channel) const {
  for (uint8_t i = 0; i < protocol::kChannelCount; ++i) {
    if (channel_at(i) != channel && protocol::is_dosing(channel_at(i)) && pulses_[i].on) {
      return true;
    }
  }
  return false;
}

uint16_t Bridge::read_median(AnalogInput input, uint8_t samples) {
  uint16_t values[kMaxSamples];
  for (uint8_t i = 0; i < samples; ++i) {
    values[i] = hal_.analog_read(input);
    service_pulses();
  }
  sort_small(values, samples);
  return values[samples / 2];
}

void Bridge::wait_ms(uint32_t ms) {
  const uint32_t start = hal_.millis();
  while (hal_.millis() - start < ms) {
    service_pulses();
    hal_.watchdog_feed();
  }
}

void Bridge::hold_off_pulse_ends(uint32_t within_ms) {
  for (;;) {
    service_pulses();
    hal_.watchdog_feed();
    bool soon = false;
    for (uint8_t i = 0; i < protocol::kChannelCount; ++i) {
      if (pulses_[i].on && remaining_ms(channel_at(i)) <= within_ms) soon = true;
    }
    if (!soon) return;
  }
}

void Bridge::service_pulses() {
  const uint32_t now = hal_.millis();
  for (uint8_t i = 0; i < protocol::kChannelCount; ++i) {
    const Pulse& pulse = pulses_[i];
    if (pulse.on && now - pulse.start_ms >= pulse.duration_ms) end_pulse(channel_at(i), PulseEnd::timer);
  }
}

void Bridge::stop_all(PulseEnd why) {
  for (uint8_t i = 0; i < protocol::kChannelCount; ++i) {
    if (pulses_[i].on) end_pulse(channel_at(i), why);
    hal_.relay_write(channel_at(i), false);  // also those the state says are off
  }
}

void Bridge::end_pulse(Channel channel, PulseEnd why) {
  Pulse& pulse = pulses_[static_cast<uint8_t>(channel)];
  hal_.relay_write(channel, false);
  pulse.on = false;
  FrameWriter event(aux_, sizeof aux_);
  event.begin_event()
      .word(Event::done)
      .text(Field::channel, protocol::name(channel))
      .number(Field::ms, hal_.millis() - pulse.on_since_ms)
      .text(Field::end, protocol::name(why));
  send_aux(event.finish());
}

void Bridge::send_nak(const Frame& frame, Nak nak, const char* line, size_t size) {
  ++counters_.naks;
  FrameWriter writer(aux_, sizeof aux_);
  if (frame.kind == protocol::FrameKind::numbered) {
    writer.begin(frame.seq);
  } else {
    writer.begin_unnumbered();
  }
  writer.word(Reply::nak).word(nak);
  // Lets a person at a terminal fix a hand-typed frame; hydrod ignores it.
  if (line != nullptr) writer.hex(Field::want, protocol::crc16(line, size - protocol::kCrcTail));
  send_aux(writer.finish());
}

void Bridge::send_aux(size_t size) { hal_.serial_write(aux_, size); }

}  // namespace firmware
}  // namespace hydro
