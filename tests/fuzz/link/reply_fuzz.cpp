// The host's side of the codec and the link's reply parser (daemon/link wire
// + messages): bytes through LineSplitter, every line through decode_line
// and every typed decoder. Decoded values must be within the ranges the
// decoders promise, and an error must name a field.
#include <string>

#include "protocol_input.hpp"
#include "hydro/link/messages.hpp"

namespace hl = hydro::link;
namespace wire = hydro::link::wire;

namespace {

void check_error(const hl::Error& e) {
  HYDRO_FUZZ_CHECK(e.kind == hl::Error::Kind::protocol && !e.message.empty(), "%s",
                   e.message.c_str());
}

template <class T, class Check>
void decoded(const hl::Result<T>& r, Check&& check) {
  if (r.ok()) check(r.value());
  else check_error(r.error());
}

void decode_all(const wire::Line& line) {
  decoded(hl::decode_hello(line), [](const hl::HelloInfo& h) {
    HYDRO_FUZZ_CHECK(h.host_timeout_ms >= 1 && h.proto >= 0, "HELLO timeout %d", h.host_timeout_ms);
    for (int ms : h.max_pulse_ms) HYDRO_FUZZ_CHECK(ms >= 0, "max %d", ms);
  });
  decoded(hl::decode_read(line), [](const hl::ReadResult& r) {
    for (const auto& adc : {r.ph_raw, r.tds_raw, r.temp_raw})
      HYDRO_FUZZ_CHECK(!adc || (*adc >= 0 && *adc <= 1023), "adc %d", *adc);
    HYDRO_FUZZ_CHECK(!r.echo_us || (*r.echo_us >= 0 && *r.echo_us <= 1'000'000), "echo");
    HYDRO_FUZZ_CHECK(r.samples >= 1 && r.samples <= 15, "n=%d", r.samples);
  });
  decoded(hl::decode_pulse(line), [](const hl::PulseReply& p) {
    HYDRO_FUZZ_CHECK(p.pulse_ms >= 1, "ms=%d", p.pulse_ms);
  });
  decoded(hl::decode_status(line), [](const hl::StatusInfo& s) {
    for (int ms : s.remaining_ms) HYDRO_FUZZ_CHECK(ms >= 0, "remaining %d", ms);
    HYDRO_FUZZ_CHECK(s.crc_errors >= 0 && s.naks >= 0 && s.duplicates >= 0 &&
                         s.long_lines >= 0 && s.up_ms >= 0,
                     "negative counter");
  });
  if (auto e = hl::decode_event(line)) {
    if (const auto* done = std::get_if<hl::DoneEvent>(&*e))
      HYDRO_FUZZ_CHECK(done->pulse_ms >= 0, "DONE ms=%d", done->pulse_ms);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto in = hydro::fuzz::split_mode(hydro::fuzz::as_text(data, size));
  std::string bytes;
  hydro::fuzz::for_each_line(in.body, [&](std::string_view l) { bytes += hydro::fuzz::seal(l, in.raw); });
  wire::LineSplitter splitter;
  // Fed in two pieces: a line may arrive split across reads.
  const std::size_t cut = bytes.size() / 3;
  for (const std::string_view part : {std::string_view(bytes).substr(0, cut),
                                      std::string_view(bytes).substr(cut)}) {
    for (const auto& piece : splitter.feed(part)) {
      if (piece.too_long) continue;
      const auto decoded_line = wire::decode_line(piece.line);
      if (const auto* line = std::get_if<wire::Line>(&decoded_line)) {
        HYDRO_FUZZ_CHECK(line->kind == wire::Line::Kind::event || line->kind == wire::Line::Kind::nak ||
                             line->seq.has_value(),
                         "reply without seq: %s", piece.line.c_str());
        for (const auto& [k, v] : line->fields) HYDRO_FUZZ_CHECK(!k.empty(), "empty key");
        decode_all(*line);
      }
    }
  }
  return 0;
}
