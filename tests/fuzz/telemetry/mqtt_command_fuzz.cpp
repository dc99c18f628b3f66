// An MQTT payload on <base>/cmd (daemon/telemetry validate_command_text),
// checked as telemetry/verdict.hpp says.
#include "telemetry/verdict.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const hydro::telemetry::CommandLimits limits;
  hydro::fuzz::check_verdict(
      hydro::telemetry::validate_command_text(hydro::fuzz::as_text(data, size), limits), limits);
  return 0;
}
