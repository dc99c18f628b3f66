#include "hydro/link/messages.hpp"

#include <charconv>
#include <limits>

namespace hydro::link {
namespace {

using protocol::Field;

// Collects the first problem while fields are read, so decoders stay linear.
class Fields {
 public:
  explicit Fields(const wire::Line& line) : line_(line) {}

  const std::string* raw(Field key) { return raw(protocol::name(key)); }
  const std::string* raw(std::string_view key) {
    const std::string* v = line_.field(key);
    if (v == nullptr) fail(std::string(key), "missing");
    return v;
  }
  std::string text(Field key) {
    const std::string* v = raw(key);
    return v != nullptr ? *v : std::string{};
  }
  // nullopt for NA (and on error, which is then recorded).
  std::optional<std::int64_t> maybe_int(Field key, std::int64_t lo, std::int64_t hi) {
    return maybe_int(std::string_view(protocol::name(key)), lo, hi);
  }
  std::optional<std::int64_t> maybe_int(std::string_view key, std::int64_t lo, std::int64_t hi) {
    const std::string* v = raw(key);
    if (v == nullptr || *v == "NA") return std::nullopt;
    std::int64_t out = 0;
    const auto [end, ec] = std::from_chars(v->data(), v->data() + v->size(), out);
    if (ec != std::errc{} || end != v->data() + v->size() || out < lo || out > hi) {
      fail(std::string(key), "not an integer in [" + std::to_string(lo) + ", " +
                                 std::to_string(hi) + "]: '" + *v + "'");
      return std::nullopt;
    }
    return out;
  }
  std::int64_t integer(Field key, std::int64_t lo = 0,
                       std::int64_t hi = std::numeric_limits<std::int32_t>::max()) {
    return integer(std::string_view(protocol::name(key)), lo, hi);
  }
  std::int64_t integer(std::string_view key, std::int64_t lo = 0,
                       std::int64_t hi = std::numeric_limits<std::int32_t>::max()) {
    const std::string* v = line_.field(key);
    if (v != nullptr && *v == "NA") {
      fail(std::string(key), "NA where a number is required");
      return 0;
    }
    return maybe_int(key, lo, hi).value_or(0);
  }
  template <class Key>
  int small(Key key, int lo = 0, int hi = std::numeric_limits<std::int32_t>::max()) {
    return static_cast<int>(integer(key, lo, hi));
  }
  Channel channel(Field key) {
    const std::string name = text(key);
    if (auto c = parse_channel(name)) return *c;
    if (error_.empty()) fail(protocol::name(key), "unknown channel '" + name + "'");
    return Channel::ph_up;
  }
  protocol::PulseEnd pulse_end(Field key) {
    const std::string name = text(key);
#define HYDRO_PULSE_END(end) \
  if (name == protocol::name(protocol::PulseEnd::end)) return protocol::PulseEnd::end;
#include "hydro/protocol/commands.def"
    if (error_.empty()) fail(protocol::name(key), "unknown end '" + name + "'");
    return protocol::PulseEnd::timer;
  }
  [[nodiscard]] bool ok() const { return error_.empty(); }
  [[nodiscard]] Error error() const {
    return Error{Error::Kind::protocol, {}, "bad " + line_.word + " reply: " + error_, false};
  }

 private:
  void fail(std::string key, std::string_view what) {
    if (error_.empty()) error_ = "field " + key + " " + std::string(what);
  }
  const wire::Line& line_;
  std::string error_;
};

template <class T>
Result<T> finish(const Fields& f, T value) {
  if (!f.ok()) return f.error();
  return value;
}

}  // namespace

std::optional<Channel> parse_channel(std::string_view name) {
  if (name.size() > 255) return std::nullopt;
  Channel c{};
  if (!protocol::find_channel(protocol::Token{name.data(), static_cast<std::uint8_t>(name.size())}, c)) {
    return std::nullopt;
  }
  return c;
}

Result<HelloInfo> decode_hello(const wire::Line& line) {
  Fields f(line);
  HelloInfo h;
  h.fw = f.text(Field::fw);
  h.proto = f.small(Field::proto);
  h.board = f.text(Field::board);
  for (Channel c : kChannels) {
    h.max_pulse_ms[static_cast<std::size_t>(c)] = f.small(std::string_view(protocol::max_field(c)));
  }
  h.host_timeout_ms = f.small(Field::timeout, 1);
  h.reset_cause = f.text(Field::reset);
  const std::string relays = f.text(Field::relays);
  const std::string_view low = protocol::name(protocol::Relays::low);
  const std::string_view high = protocol::name(protocol::Relays::high);
  if (relays == low) {
    h.relays = RelayPolarity::active_low;
  } else if (relays != high && f.ok()) {
    return Error{Error::Kind::protocol, {},
                 "bad HELLO reply: field " + std::string(protocol::name(Field::relays)) + " is '" +
                     relays + "', expected " + std::string(high) + " or " + std::string(low),
                 false};
  }
  return finish(f, std::move(h));
}

Result<ReadResult> decode_read(const wire::Line& line) {
  Fields f(line);
  ReadResult r;
  auto adc = [&f](Field key) -> std::optional<int> {
    auto v = f.maybe_int(key, 0, 1023);
    if (!v) return std::nullopt;
    return static_cast<int>(*v);
  };
  r.ph_raw = adc(Field::ph);
  r.tds_raw = adc(Field::tds);
  r.temp_raw = adc(Field::temp);
  r.echo_us = f.maybe_int(Field::echo_us, 0, 1'000'000);
  r.samples = f.small(Field::samples, static_cast<int>(protocol::limits::read_samples_min),
                      static_cast<int>(protocol::limits::read_samples_max));
  return finish(f, r);
}

Result<PulseReply> decode_pulse(const wire::Line& line) {
  Fields f(line);
  PulseReply p;
  p.channel = f.channel(Field::channel);
  p.pulse_ms = f.small(Field::ms, 1);
  return finish(f, p);
}

Result<StatusInfo> decode_status(const wire::Line& line) {
  Fields f(line);
  StatusInfo s;
  for (Channel c : kChannels) {
    s.remaining_ms[static_cast<std::size_t>(c)] = f.small(channel_name(c));
  }
  s.failsafe = f.small(Field::failsafe, 0, 1) == 1;
  constexpr std::int64_t kMax = std::numeric_limits<std::int64_t>::max();
  s.crc_errors = f.integer(Field::crc_err, 0, kMax);
  s.naks = f.integer(Field::nak, 0, kMax);
  s.duplicates = f.integer(Field::dup, 0, kMax);
  s.long_lines = f.integer(Field::long_lines, 0, kMax);
  s.up_ms = f.integer(Field::up_ms, 0, kMax);
  return finish(f, s);
}

std::optional<Event> decode_event(const wire::Line& line) {
  Fields f(line);
  using protocol::Event;
  if (line.word == protocol::name(Event::boot)) {
    BootEvent e{f.text(Field::fw), f.small(Field::proto), f.text(Field::reset)};
    if (f.ok()) return e;
  } else if (line.word == protocol::name(Event::done)) {
    DoneEvent e{f.channel(Field::channel), f.small(Field::ms), f.pulse_end(Field::end)};
    if (f.ok()) return e;
  } else if (line.word == protocol::name(Event::failsafe)) {
    FailsafeEvent e{f.text(Field::reason)};
    if (f.ok()) return e;
  }
  return std::nullopt;
}

}  // namespace hydro::link
