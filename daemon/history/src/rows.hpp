#pragma once
// Internals of the read side (hydro::history_read), shared with the writer:
// how a row of each table becomes a record or JSON, and the query itself.
#include <optional>
#include <string_view>

#include <nlohmann/json.hpp>

#include "hydro/history/read.hpp"
#include "sqlite.hpp"

namespace hydro::history {

std::optional<DoseState> dose_state_from_string(std::string_view s);

inline constexpr const char* kDoseSelect =
    "SELECT id, pump, pulse_ms, volume_ml, reason, state, created_ms, sent_ms, finished_ms, "
    "error FROM doses";
DoseRecord read_dose(const sql::Stmt& q);  // a row of kDoseSelect
nlohmann::json event_row(const sql::Stmt& q);  // columns seq, t_ms, body
// The `history` request on any connection (the daemon's, or a reader's).
nlohmann::json run_query(sql::Db& db, const HistoryQuery& q);
// A kv row as JSON; HistoryError when it is not valid JSON.
std::optional<nlohmann::json> load_state(sql::Db& db, std::string_view key);

}  // namespace hydro::history
