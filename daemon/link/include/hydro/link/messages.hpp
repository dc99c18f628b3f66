#pragma once
// Typed decoding of the firmware's reply and event lines (PROTOCOL.md
// "Commands" and "Events"). Missing or malformed fields are protocol errors
// that name the field; NA is kept as "no value", never turned into 0.
#include "hydro/link/types.hpp"
#include "hydro/link/wire.hpp"

#include <optional>

namespace hydro::link {

Result<HelloInfo> decode_hello(const wire::Line&);
Result<ReadResult> decode_read(const wire::Line&);
Result<PulseReply> decode_pulse(const wire::Line&);
Result<StatusInfo> decode_status(const wire::Line&);
// nullopt for an unknown event name or malformed fields.
std::optional<Event> decode_event(const wire::Line&);

}  // namespace hydro::link
