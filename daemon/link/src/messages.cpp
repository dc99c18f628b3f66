#include "hydro/link/messages.hpp"

#include <charconv>
#include <limits>

namespace hydro::link {
namespace {

// Collects the first problem while fields are read, so decoders stay linear.
class Fields {
 public:
  explicit Fields(const wire::Line& line) : line_(line) {}

  const std::string* raw(std::string_view key) {
    const std::string* v = line_.field(key);
    if (v == nullptr) fail(std::string(key), "missing");
    return v;
  }
  std::string text(std::string_view key) {
    const std::string* v = raw(key);
    return v != nullptr ? *v : std::string{};
  }
  // nullopt for NA (and on error, which is then recorded).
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
  std::int64_t integer(std::string_view key, std::int64_t lo = 0,
                       std::int64_t hi = std::numeric_limits<std::int32_t>::max()) {
    const std::string* v = line_.field(key);
    if (v != nullptr && *v == "NA") {
      fail(std::string(key), "NA where a number is required");
      return 0;
    }
    return maybe_int(key, lo, hi).value_or(0);
  }
  int small(std::string_view key, int lo = 0, int hi = std::numeric_limits<std::int32_t>::max()) {
    return static_cast<int>(integer(key, lo, hi));
  }
  Channel channel(std::string_view key) {
    const std::string name = text(key);
    if (auto c = parse_channel(name)) return *c;
    if (error_.empty()) fail(std::string(key), "unknown channel '" + name + "'");
    return Channel::ph_up;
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

std::string_view kind_name(Error::Kind k) {
  switch (k) {
    case Error::Kind::not_linked: return "not_linked";
    case Error::Kind::link_lost: return "link_lost";
    case Error::Kind::refused: return "refused";
    case Error::Kind::protocol: return "protocol";
    case Error::Kind::stopped: return "stopped";
  }
  return "unknown";
}

Result<HelloInfo> decode_hello(const wire::Line& line) {
  Fields f(line);
  HelloInfo h;
  h.fw = f.text("fw");
  h.proto = f.small("proto");
  h.board = f.text("board");
  for (Channel c : kChannels) {
    h.max_pulse_ms[static_cast<std::size_t>(c)] = f.small("max_" + std::string(channel_name(c)));
  }
  h.host_timeout_ms = f.small("timeout", 1);
  h.reset_cause = f.text("reset");
  const std::string relays = f.text("relays");
  if (relays == "low") {
    h.relays = RelayPolarity::active_low;
  } else if (relays != "high" && f.ok()) {
    return Error{Error::Kind::protocol, {}, "bad HELLO reply: field relays is '" + relays +
                                                "', expected high or low", false};
  }
  return finish(f, std::move(h));
}

Result<ReadResult> decode_read(const wire::Line& line) {
  Fields f(line);
  ReadResult r;
  auto adc = [&f](std::string_view key) -> std::optional<int> {
    auto v = f.maybe_int(key, 0, 1023);
    if (!v) return std::nullopt;
    return static_cast<int>(*v);
  };
  r.ph_raw = adc("ph");
  r.tds_raw = adc("tds");
  r.temp_raw = adc("temp");
  r.echo_us = f.maybe_int("echo_us", 0, 1'000'000);
  r.samples = f.small("n", 1, 15);
  return finish(f, r);
}

Result<PulseReply> decode_pulse(const wire::Line& line) {
  Fields f(line);
  PulseReply p;
  p.channel = f.channel("ch");
  p.pulse_ms = f.small("ms", 1);
  return finish(f, p);
}

Result<StatusInfo> decode_status(const wire::Line& line) {
  Fields f(line);
  StatusInfo s;
  for (Channel c : kChannels) {
    s.remaining_ms[static_cast<std::size_t>(c)] = f.small(channel_name(c));
  }
  s.failsafe = f.small("failsafe", 0, 1) == 1;
  constexpr std::int64_t kMax = std::numeric_limits<std::int64_t>::max();
  s.crc_errors = f.integer("crc_err", 0, kMax);
  s.naks = f.integer("nak", 0, kMax);
  s.duplicates = f.integer("dup", 0, kMax);
  s.rx_overflows = f.integer("rx_ovf", 0, kMax);
  s.up_ms = f.integer("up_ms", 0, kMax);
  return finish(f, s);
}

Result<PingReply> decode_ping(const wire::Line& line) {
  Fields f(line);
  PingReply p;
  p.up_ms = f.integer("up_ms", 0, std::numeric_limits<std::int64_t>::max());
  return finish(f, p);
}

std::optional<Event> decode_event(const wire::Line& line) {
  Fields f(line);
  if (line.word == "BOOT") {
    BootEvent e{f.text("fw"), f.small("proto"), f.text("reset")};
    if (f.ok()) return e;
  } else if (line.word == "DONE") {
    DoneEvent e{f.channel("ch"), f.small("ms"), f.text("end")};
    if (f.ok()) return e;
  } else if (line.word == "FAILSAFE") {
    FailsafeEvent e{f.text("reason")};
    if (f.ok()) return e;
  }
  return std::nullopt;
}

}  // namespace hydro::link
