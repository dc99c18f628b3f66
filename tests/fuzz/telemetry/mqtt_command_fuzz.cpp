// An MQTT payload on <base>/cmd (telemetry validate_command_text, then the
// dispatcher's parse with a remote origin), checked as telemetry/verdict.hpp
// says: the reply and the state published after it must serialise.
#include "telemetry/verdict.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  hydro::fuzz::check_verdict(hydro::telemetry::validate_command_text(hydro::fuzz::as_text(data, size)));
  return 0;
}
