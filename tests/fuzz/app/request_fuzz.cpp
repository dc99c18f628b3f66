// A control socket request line (daemon/app): parsed as the control server
// does (json_text::parse; an error is answered "bad_request") and then by
// parse_request. A request is either a command or an error with a code and
// a message; a dose never exceeds the manual limit.
#include <string>

#include "fuzz_input.hpp"
#include "hydro/app/requests.hpp"
#include "hydro/common/json_text.hpp"
#include "hydro/common/limits.hpp"

using nlohmann::json;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string line(hydro::fuzz::as_text(data, size));
  [&] {
    const auto text = hydro::json_text::parse(line);
    if (!text.ok()) return;  // answered "invalid JSON"
    const json& request = text.value;
    const auto parsed = hydro::app::parse_request(request, 1'714'557'600'000);
    // The reply echoes the id: it must serialise.
    (void)parsed.id.dump(-1, ' ', false, json::error_handler_t::replace);
    if (!parsed.command) {
      HYDRO_FUZZ_CHECK(parsed.error_code == "bad_request" || parsed.error_code == "unknown_command",
                       "code %s", parsed.error_code.c_str());
      HYDRO_FUZZ_CHECK(!parsed.error_message.empty(), "error without a message");
      return;
    }
    if (const auto* dose = std::get_if<hydro::app::DoseCmd>(&*parsed.command)) {
      HYDRO_FUZZ_CHECK(dose->pulse_ms.has_value() != dose->volume_ml.has_value(), "ms and ml");
      HYDRO_FUZZ_CHECK(!dose->pulse_ms || (*dose->pulse_ms >= 1 &&
                                           *dose->pulse_ms <= hydro::limits::kMaxManualDoseMs),
                       "ms=%d", *dose->pulse_ms);
      HYDRO_FUZZ_CHECK(!dose->volume_ml || (*dose->volume_ml > 0 && *dose->volume_ml <= 1e6),
                       "ml=%g", *dose->volume_ml);
    }
    if (const auto* h = std::get_if<hydro::app::HistoryCmd>(&*parsed.command)) {
      HYDRO_FUZZ_CHECK(h->query.since_ms <= h->query.until_ms && !h->query.kinds.empty() &&
                           h->query.limit >= 1 &&
                           h->query.limit <= hydro::history::HistoryQuery::kMaxLimit &&
                           h->query.bucket_ms >= 0,
                       "history query out of range");
    }
  }();
  return 0;
}
