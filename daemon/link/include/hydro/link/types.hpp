#pragma once
// Plain data exchanged between the serial link and its owner (hydrod's app):
// typed firmware replies, unsolicited events and request errors.
#include "hydro/protocol/codec.h"

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>

namespace hydro::link {

// Relay channels, from the shared protocol table.
using Channel = protocol::Channel;
inline constexpr std::size_t kChannelCount = protocol::kChannelCount;
// The table numbers channels 0..kChannelCount-1.
inline constexpr auto kChannels = [] {
  std::array<Channel, kChannelCount> all{};
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<Channel>(i);
  return all;
}();
inline std::string_view channel_name(Channel c) { return protocol::name(c); }
std::optional<Channel> parse_channel(std::string_view);

enum class RelayPolarity : std::uint8_t { active_high, active_low };

struct HelloInfo {
  std::string fw;                       // e.g. "hydro-bridge/1.0.0"
  int proto = 0;                        // protocol version spoken by the firmware
  std::string board;                    // e.g. "mega2560"
  std::array<int, kChannelCount> max_pulse_ms{};    // compiled cap per channel, indexed by Channel
  int host_timeout_ms = 0;              // firmware failsafe after this much host silence
  std::string reset_cause;              // POWER EXT BOD WDT JTAG UNKNOWN
  RelayPolarity relays = RelayPolarity::active_high;
  [[nodiscard]] int max_ms(Channel c) const { return max_pulse_ms[static_cast<std::size_t>(c)]; }
};

// Raw values as the firmware measured them; nullopt where it sent NA (probe at a
// rail, sonar without echo): never a fake number.
struct ReadResult {
  std::optional<int> ph_raw;
  std::optional<int> tds_raw;
  std::optional<int> temp_raw;
  std::optional<std::int64_t> echo_us;
  int samples = 0;
};

struct PulseReply {
  Channel channel = Channel::ph_up;
  int pulse_ms = 0;
};

struct StatusInfo {
  std::array<int, kChannelCount> remaining_ms{};  // per Channel, 0 = off
  bool failsafe = false;              // latched until CLEAR
  std::int64_t crc_errors = 0;        // firmware-side counters
  std::int64_t naks = 0;
  std::int64_t duplicates = 0;
  std::int64_t long_lines = 0;        // lines over max_line, discarded (NAK long)
  std::int64_t up_ms = 0;
  [[nodiscard]] int remaining(Channel c) const { return remaining_ms[static_cast<std::size_t>(c)]; }
};

// `! BOOT`: the MCU (re)started; every relay is off and any pulse ended early.
struct BootEvent {
  std::string fw;
  int proto = 0;
  std::string reset_cause;
};
// `! DONE`: a pulse ran its full time and the relay is off again.
struct DoneEvent {
  Channel channel = Channel::ph_up;
  int pulse_ms = 0;  // how long the relay was on, measured by the MCU
  protocol::PulseEnd end = protocol::PulseEnd::timer;  // ran out, STOP/RESET, or failsafe
};
// `! FAILSAFE`: the firmware turned every relay off on its own and latched.
struct FailsafeEvent {
  std::string reason;
};
using Event = std::variant<BootEvent, DoneEvent, FailsafeEvent>;

struct Error {
  enum class Kind : std::uint8_t {
    not_linked,  // refused locally: the link is not up, nothing was sent
    link_lost,   // the link went down while this request was queued or in flight
    refused,     // the firmware answered ERR, or NAK unknown/args: nothing executed
    protocol,    // the reply could not be understood
    stopped,     // the link is being stopped
  };
  Kind kind = Kind::protocol;
  std::string code;             // refused: the ERR code (cap, busy, ...) or NAK reason (unknown, args)
  std::string message;          // human-readable, names what went wrong
  bool maybe_executed = false;  // link_lost after the frame was sent: the outcome is unknown
};

// A request's outcome: a value or an Error (std::expected is C++23).
template <class T>
class Result {
 public:
  Result(T value) : v_(std::move(value)) {}          // NOLINT(google-explicit-constructor)
  Result(Error error) : v_(std::move(error)) {}      // NOLINT(google-explicit-constructor)
  [[nodiscard]] bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }
  [[nodiscard]] const T& value() const { return std::get<0>(v_); }
  [[nodiscard]] T& value() { return std::get<0>(v_); }
  [[nodiscard]] const Error& error() const { return std::get<1>(v_); }
  const T* operator->() const { return &value(); }
  const T& operator*() const { return value(); }

 private:
  std::variant<T, Error> v_;
};

// Replies that carry nothing but success (STOP, CLEAR).
struct Done {};

}  // namespace hydro::link
