// A Blynk downlink (daemon/telemetry payloads): a write to a control
// datastream becomes a command (blynk_downlink_command) that is validated
// like an MQTT one (telemetry/verdict.hpp; the reply and the state publish
// after it must serialise), and a downlink/redirect payload
// becomes a broker URL (parse_redirect) or is refused, and a downlink/diag
// payload becomes one bounded, printable log text (parse_blynk_diag).
// Input: a first line "pause", "ack", "dose_ms PUMP", "dose_ml PUMP",
// "redirect" or "diag", then the payload; any other first line tries every kind.
#include <string>

#include "telemetry/verdict.hpp"
#include "hydro/telemetry/blynk_diag.hpp"
#include "hydro/telemetry/payloads.hpp"

namespace ht = hydro::telemetry;

namespace {

void control(ht::BlynkControl::Kind kind, const std::string& pump, std::string_view payload) {
  const auto dc = ht::blynk_downlink_command({kind, pump}, "V1", payload);
  if (!dc.request) {
    HYDRO_FUZZ_CHECK(!dc.error.empty(), "refused without a reason");
    hydro::fuzz::check_publishes(hydro::error_reply("blynk-V1", "bad_request", dc.error));
    return;
  }
  hydro::fuzz::check_verdict(ht::validate_command(*dc.request));
}

void redirect(std::string_view payload) {
  for (bool tls : {false, true}) {
    if (const auto url = ht::parse_redirect(payload, tls, 8883))
      HYDRO_FUZZ_CHECK(url->rfind("tcp://", 0) == 0 || url->rfind("ssl://", 0) == 0, "%s",
                       url->c_str());
  }
}

void diag(std::string_view payload) {
  const auto d = ht::parse_blynk_diag(payload);
  // Each byte of the payload kept is at most 4 (\xNN), then "...".
  HYDRO_FUZZ_CHECK(!d.text.empty() && d.text.size() <= 4 * ht::kMaxDiagTextChars + 3,
                   "diag text of %zu bytes", d.text.size());
  for (const char c : d.text)
    HYDRO_FUZZ_CHECK(static_cast<unsigned char>(c) >= 0x20 && c != 0x7f,
                     "control byte 0x%02x in the diag text",
                     static_cast<unsigned>(static_cast<unsigned char>(c)));
  hydro::fuzz::check_serialises(nlohmann::json{{"text", d.text}}, "the diag text");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text = hydro::fuzz::as_text(data, size);
  const std::size_t nl = text.find('\n');
  const std::string_view header = text.substr(0, nl);
  const std::string_view payload = nl == std::string_view::npos ? std::string_view{} : text.substr(nl + 1);
  using Kind = ht::BlynkControl::Kind;
  const std::string pump(header.size() > 8 ? header.substr(8) : std::string_view("ph_up"));
  if (header == "pause") control(Kind::pause, "", payload);
  else if (header == "ack") control(Kind::ack, "", payload);
  else if (header.rfind("dose_ms ", 0) == 0) control(Kind::dose_ms, pump, payload);
  else if (header.rfind("dose_ml ", 0) == 0) control(Kind::dose_ml, pump, payload);
  else if (header == "redirect") redirect(payload);
  else if (header == "diag") diag(payload);
  else {
    for (Kind k : {Kind::pause, Kind::dose_ms, Kind::dose_ml, Kind::ack}) control(k, "ab_mix", text);
    redirect(text);
    diag(text);
  }
  return 0;
}
