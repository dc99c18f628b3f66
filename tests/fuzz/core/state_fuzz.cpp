// The persistent state hydrod keeps in its SQLite kv table (daemon/core
// PersistentState, daemon/app Calibration): the stored text is parsed as
// History::load_state does (json::parse; parse_error is an error) and then
// as Daemon's startup does (any std::exception refuses to start, never a
// crash). What loads must survive to_json -> from_json unchanged, so a
// restart never changes the day's totals.
#include <string>

#include "fuzz_input.hpp"
#include "hydro/app/calibration.hpp"
#include "hydro/core/controller.hpp"
#include "hydro/common/json_text.hpp"

using nlohmann::json;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(hydro::fuzz::as_text(data, size));
  [&] {
    const auto parsed = hydro::json_text::parse(text);
    if (!parsed.ok()) return;  // HistoryError: refuses to start
    const json& saved = parsed.value;
    try {
      const auto state = hydro::core::persistent_state_from_json(saved);
      const json once = hydro::core::to_json(state);
      const json twice = hydro::core::to_json(hydro::core::persistent_state_from_json(once));
      HYDRO_FUZZ_CHECK(once == twice, "state changed on a round trip:\n%s\n%s", once.dump().c_str(),
                       twice.dump().c_str());
    } catch (const std::exception&) {
      // "the saved controller state ... is unreadable; refusing to start"
    }
    try {
      const auto cal = hydro::app::calibration_from_json(saved);
      const json once = hydro::app::to_json(cal);
      const json twice = hydro::app::to_json(hydro::app::calibration_from_json(once));
      HYDRO_FUZZ_CHECK(once == twice, "calibration changed on a round trip:\n%s\n%s",
                       once.dump().c_str(), twice.dump().c_str());
    } catch (const std::exception&) {
    }
  }();
  return 0;
}
