// The `history` request: argument parsing and the rows it returns
// (docs/socket.md).
#include "hydro/common/conductivity.hpp"
#include "hydro/common/json_text.hpp"
#include "hydro/common/limits.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <set>
#include <stdexcept>
#include <vector>

#include "hydro/history/time.hpp"
#include "rows.hpp"

namespace hydro::history {

using nlohmann::json;

namespace {

[[noreturn]] void bad(const std::string& msg) { throw std::invalid_argument("history: " + msg); }

std::int64_t seconds_arg(const json& v, const char* name) {
  if (!v.is_number() || !std::isfinite(v.get<double>())) {
    bad(std::string(name) + " must be a number (unix seconds), not " + v.dump());
  }
  const double s = v.get<double>();
  if (s < 0 || s > static_cast<double>(limits::kMaxHistoryTimeS)) bad(std::string(name) + " is out of range: " + v.dump());
  return std::llround(s * 1000.0);
}

json opt(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }
json opt(const std::optional<std::int64_t>& v) { return v ? json(*v) : json(nullptr); }
json opt_time(const std::optional<std::int64_t>& v) {
  return v ? json(iso8601_utc(*v)) : json(nullptr);
}
json opt_text(const sql::Stmt& q, int col) {
  return q.is_null(col) ? json(nullptr) : json(q.text(col));
}

json split_faults(const std::string& joined) {
  std::set<std::string> names;
  std::size_t start = 0;
  while (start < joined.size()) {
    const auto end = std::min(joined.find(',', start), joined.size());
    if (end > start) names.insert(joined.substr(start, end - start));
    start = end + 1;
  }
  return json(names);
}

// One kind's share of a page. `sql` selects newest first and ends in
// "LIMIT ?3"; the selected set is its newest `limit` rows, returned oldest
// first from `offset`, at most `budget` of them.
struct Slice {
  json rows = json::array();
  bool truncated = false;   // more than `limit` rows lie in the range
  std::size_t next = 0;     // offset of the next page, 0 when this kind is complete
};

using RowFn = std::function<json(const sql::Stmt&)>;

Slice page_rows(sql::Db& db, const std::string& sql, std::int64_t since_ms, std::int64_t until_ms,
                std::size_t limit, std::size_t offset, std::size_t budget, RowFn row) {
  Slice out;
  sql::Stmt count(db, "SELECT COUNT(*) FROM (" + sql + ")");
  count.bind(1, since_ms).bind(2, until_ms).bind(3, static_cast<std::int64_t>(limit) + 1);
  count.step();
  const auto found = static_cast<std::size_t>(count.int64(0));
  out.truncated = found > limit;
  const std::size_t selected = std::min(found, limit);
  if (offset >= selected) return out;
  // Oldest-first [offset, offset + take) is newest-first [selected - offset - take, selected - offset).
  const std::size_t take = std::min(budget, selected - offset);
  sql::Stmt q(db, sql + " OFFSET ?4");
  q.bind(1, since_ms).bind(2, until_ms).bind(3, static_cast<std::int64_t>(take));
  q.bind(4, static_cast<std::int64_t>(selected - offset - take));
  while (q.step()) out.rows.push_back(row(q));
  std::reverse(out.rows.begin(), out.rows.end());
  if (offset + take < selected) out.next = offset + take;
  return out;
}

}  // namespace

HistoryQuery parse_history_query(const json& req, std::int64_t now_ms) {
  if (!req.is_object()) bad("request must be a JSON object");
  HistoryQuery q;
  for (const auto& [key, v] : req.items()) {
    if (key != "id" && key != "cmd" && key != "since_s" && key != "until_s" && key != "kinds" &&
        key != "limit" && key != "bucket_s" && key != "offset") {
      bad("unknown argument '" + key + "'");
    }
  }
  q.until_ms = req.contains("until_s") ? seconds_arg(req["until_s"], "until_s") : now_ms;
  q.since_ms = req.contains("since_s") ? seconds_arg(req["since_s"], "since_s")
                                       : q.until_ms - HistoryQuery::kDefaultSpanMs;
  if (q.since_ms > q.until_ms) bad("since_s must not be after until_s");
  if (req.contains("kinds")) {
    const auto& kinds = req["kinds"];
    if (!kinds.is_array() || kinds.empty()) bad("kinds must be a non-empty array of strings");
    for (const auto& k : kinds) {
      if (!k.is_string() || std::find(std::begin(kKinds), std::end(kKinds),
                                      k.get<std::string>()) == std::end(kKinds)) {
        bad("unknown kind " + k.dump() +
            " (expected readings, doses, cycles, alarms, fills or events)");
      }
      q.kinds.insert(k.get<std::string>());
    }
  } else {
    q.kinds.insert(std::begin(kKinds), std::end(kKinds));
  }
  if (req.contains("limit")) {
    const auto& l = req["limit"];
    if (!l.is_number_integer() || l.get<std::int64_t>() < 1 ||
        l.get<std::int64_t>() > static_cast<std::int64_t>(HistoryQuery::kMaxLimit)) {
      bad("limit must be an integer in 1.." + std::to_string(HistoryQuery::kMaxLimit) +
          ", not " + l.dump());
    }
    q.limit = l.get<std::size_t>();
  }
  if (req.contains("offset")) {
    const auto& o = req["offset"];
    if (!o.is_number_integer() || o.get<std::int64_t>() < 0 ||
        o.get<std::int64_t>() >= static_cast<std::int64_t>(q.limit)) {
      bad("offset must be an integer in 0.." + std::to_string(q.limit - 1) + ", not " + o.dump());
    }
    q.offset = o.get<std::size_t>();
  }
  if (req.contains("bucket_s")) {
    const auto& b = req["bucket_s"];
    if (!b.is_number() || !std::isfinite(b.get<double>()) || b.get<double>() < 0 ||
        b.get<double>() > HistoryQuery::kMaxBucketS) {
      bad("bucket_s must be a number of seconds in 0..2678400, not " + b.dump());
    }
    q.bucket_ms = std::llround(b.get<double>() * 1000.0);
    if (q.bucket_ms != 0 && q.bucket_ms < 1000) bad("bucket_s must be 0 or at least 1");
  }
  return q;
}

const char* to_string(DoseState s) {
  switch (s) {
    case DoseState::pending: return "pending";
    case DoseState::sent: return "sent";
    case DoseState::done: return "done";
    case DoseState::rejected: return "rejected";
    case DoseState::interrupted: return "interrupted";
  }
  return "?";
}

std::optional<DoseState> dose_state_from_string(std::string_view s) {
  for (auto st : {DoseState::pending, DoseState::sent, DoseState::done, DoseState::rejected,
                  DoseState::interrupted}) {
    if (s == to_string(st)) return st;
  }
  return std::nullopt;
}

DoseRecord read_dose(const sql::Stmt& q) {
  DoseRecord d;
  d.id = q.int64(0);
  d.pump = q.text(1);
  d.pulse_ms = static_cast<int>(q.int64(2));
  d.volume_ml = q.real(3);
  d.reason = q.text(4);
  d.state = dose_state_from_string(q.text(5)).value_or(DoseState::interrupted);
  d.created_ms = q.int64(6);
  d.sent_ms = q.opt_int64(7);
  d.finished_ms = q.opt_int64(8);
  d.error = q.text(9);
  return d;
}

json event_row(const sql::Stmt& q) {
  json e = json_text::parse(q.text(2)).value;
  if (!e.is_object()) e = json::object({{"type", "corrupt"}});
  e["seq"] = q.int64(0);
  e["time"] = iso8601_utc(q.int64(1));
  return e;
}

std::optional<json> load_state(sql::Db& db, std::string_view key) {
  sql::Stmt q(db, "SELECT value FROM kv WHERE key=?");
  q.bind(1, key);
  if (!q.step()) return std::nullopt;
  auto parsed = json_text::parse(q.text(0));
  if (!parsed.ok())
    throw HistoryError("history database " + db.path() + ": state '" + std::string(key) +
                       "' is not valid JSON: " + parsed.error->str());
  return std::move(parsed.value);
}

namespace {

// ---- one row of each kind, as the reply shows it ----

// Raw readings and bucket averages share their first five columns; a raw row
// then has its ADC values, a bucket its sample count.
json reading_row(const sql::Stmt& q, bool bucketed, conductivity::TdsScale scale) {
  const auto tds = q.opt_real(2);
  json r = {{"time", iso8601_utc(q.int64(0))},
            {"ph", opt(q.opt_real(1))},
            {"tds_ppm", opt(tds)},
            {"ec_ms_cm", tds ? json(conductivity::ec_ms_cm_from_ppm(*tds, scale)) : json(nullptr)},
            {"temperature_c", opt(q.opt_real(3))},
            {"volume_l", opt(q.opt_real(4))}};
  if (bucketed) {
    r["n"] = q.int64(5);
  } else {
    r["raw"] = {{"ph_adc", opt(q.opt_int64(5))},
                {"tds_adc", opt(q.opt_int64(6))},
                {"temp_adc", opt(q.opt_int64(7))},
                {"echo_us", opt(q.opt_int64(8))}};
  }
  r["faults"] = split_faults(q.text(bucketed ? 6 : 9));
  return r;
}

json dose_row(const sql::Stmt& q) {
  const DoseRecord d = read_dose(q);
  return {{"id", d.id},
          {"pump", d.pump},
          {"pulse_ms", d.pulse_ms},
          {"volume_ml", d.volume_ml},
          {"reason", d.reason},
          {"state", to_string(d.state)},
          {"created_at", iso8601_utc(d.created_ms)},
          {"sent_at", opt_time(d.sent_ms)},
          {"finished_at", opt_time(d.finished_ms)},
          {"error", d.error.empty() ? json(nullptr) : json(d.error)}};
}

json cycle_row(const sql::Stmt& q) {
  return {{"time", iso8601_utc(q.int64(0))},
          {"from", q.text(1)},
          {"to", q.text(2)},
          {"detail", q.text(3)}};
}

json alarm_row(const sql::Stmt& q) {
  return {{"id", q.int64(0)},
          {"code", q.text(1)},
          {"message", q.text(2)},
          {"raised_at", iso8601_utc(q.int64(3))},
          {"cleared_at", opt_time(q.opt_int64(4))},
          {"cleared_reason", opt_text(q, 5)},
          {"acked_at", opt_time(q.opt_int64(6))},
          {"acked_by", opt_text(q, 7)}};
}

json fill_row(const sql::Stmt& q) {
  return {{"id", q.int64(0)},
          {"started_at", iso8601_utc(q.int64(1))},
          {"finished_at", opt_time(q.opt_int64(2))},
          {"start_volume_l", opt(q.opt_real(3))},
          {"end_volume_l", opt(q.opt_real(4))},
          {"outcome", q.text(5)},
          {"reason", q.text(6)}};
}

// ---- what each kind selects ----

// Each binds since/until as ?1/?2 and the row count as ?3, newest first.
struct KindQuery {
  const char* kind;
  std::string sql;
  RowFn row;
};

// The scale hydrod runs at (sensors.tds.ec_scale), which it keeps in the
// database so a copied file reads the same; EC is each ppm at that scale.
conductivity::TdsScale stored_scale(sql::Db& db) {
  const auto saved = load_state(db, kTdsScaleKey);
  if (saved && saved->is_number())
    if (auto s = conductivity::scale_from_factor(saved->get<double>())) return *s;
  return conductivity::kDefaultScale;
}

std::vector<KindQuery> kind_queries(std::int64_t bucket_ms, conductivity::TdsScale scale) {
  const std::string bucket = std::to_string(bucket_ms);
  return {
      bucket_ms == 0
          ? KindQuery{"readings",
                      "SELECT t_ms, ph, tds_ppm, temperature_c, volume_l, ph_adc, tds_adc, "
                      "temp_adc, echo_us, faults FROM readings WHERE t_ms BETWEEN ?1 AND ?2 "
                      "ORDER BY t_ms DESC, id DESC LIMIT ?3",
                      [scale](const sql::Stmt& q) { return reading_row(q, false, scale); }}
          : KindQuery{"readings",
                      "SELECT (t_ms / " + bucket + ") * " + bucket +
                          " AS bt, AVG(ph), AVG(tds_ppm), AVG(temperature_c), AVG(volume_l), "
                          "COUNT(*), GROUP_CONCAT(NULLIF(faults, '')) FROM readings "
                          "WHERE t_ms BETWEEN ?1 AND ?2 GROUP BY bt ORDER BY bt DESC LIMIT ?3",
                      [scale](const sql::Stmt& q) { return reading_row(q, true, scale); }},
      {"doses",
       std::string(kDoseSelect) +
           " WHERE created_ms BETWEEN ?1 AND ?2 ORDER BY created_ms DESC, id DESC LIMIT ?3",
       dose_row},
      {"cycles",
       "SELECT t_ms, from_state, to_state, detail FROM cycles WHERE t_ms BETWEEN ?1 AND ?2 "
       "ORDER BY t_ms DESC, id DESC LIMIT ?3",
       cycle_row},
      // Alarms and fills that overlap the range, not only those that began in
      // it: an alarm raised yesterday and still open belongs in today's history.
      {"alarms",
       "SELECT id, code, message, raised_ms, cleared_ms, cleared_reason, acked_ms, acked_by "
       "FROM alarms WHERE raised_ms <= ?2 AND (cleared_ms IS NULL OR cleared_ms >= ?1) "
       "ORDER BY raised_ms DESC, id DESC LIMIT ?3",
       alarm_row},
      {"fills",
       "SELECT id, started_ms, finished_ms, start_volume_l, end_volume_l, outcome, reason "
       "FROM fills WHERE started_ms <= ?2 AND (finished_ms IS NULL OR finished_ms >= ?1) "
       "ORDER BY started_ms DESC, id DESC LIMIT ?3",
       fill_row},
      {"events",
       "SELECT seq, t_ms, body FROM events WHERE t_ms BETWEEN ?1 AND ?2 "
       "ORDER BY seq DESC LIMIT ?3",
       event_row},
  };
}

// ---- one reply page ----

// Kinds come in kKinds order and share the page's row budget; the query's
// offset belongs to the first one. Once the page is full, the rest go to the
// next page, whose request the reply carries.
class Page {
 public:
  Page(sql::Db& db, const HistoryQuery& hq) : db_(db), hq_(hq), budget_(hq.page_rows) {
    out_["since"] = iso8601_utc(hq.since_ms);
    out_["until"] = iso8601_utc(hq.until_ms);
  }

  void add(const KindQuery& k) {
    const std::size_t offset = first_ ? hq_.offset : 0;
    first_ = false;
    if (!next_kinds_.empty() || budget_ == 0) {
      if (next_kinds_.empty()) next_offset_ = offset;
      next_kinds_.push_back(k.kind);
      return;
    }
    Slice s = page_rows(db_, k.sql, hq_.since_ms, hq_.until_ms, hq_.limit, offset, budget_, k.row);
    budget_ -= s.rows.size();
    out_[k.kind] = std::move(s.rows);
    if (s.truncated) truncated_.push_back(k.kind);
    if (s.next != 0) {
      next_kinds_.push_back(k.kind);
      next_offset_ = s.next;
    }
  }

  json finish() && {
    out_["truncated"] = std::move(truncated_);
    out_["next"] = next_kinds_.empty() ? json(nullptr) : next_request();
    return std::move(out_);
  }

 private:
  // The range is pinned, so rows added meanwhile cannot shift the pages.
  [[nodiscard]] json next_request() const {
    return {{"cmd", "history"},
            {"since_s", static_cast<double>(hq_.since_ms) / 1000.0},
            {"until_s", static_cast<double>(hq_.until_ms) / 1000.0},
            {"kinds", next_kinds_},
            {"limit", hq_.limit},
            {"bucket_s", static_cast<double>(hq_.bucket_ms) / 1000.0},
            {"offset", next_offset_}};
  }

  sql::Db& db_;
  const HistoryQuery& hq_;
  std::size_t budget_;
  bool first_ = true;
  json out_ = json::object();
  json truncated_ = json::array();
  json next_kinds_ = json::array();
  std::size_t next_offset_ = 0;
};

}  // namespace

json run_query(sql::Db& db, const HistoryQuery& hq) {
  Page page(db, hq);
  for (const auto& k : kind_queries(hq.bucket_ms, stored_scale(db))) {
    if (hq.kinds.count(k.kind) != 0) page.add(k);
  }
  return std::move(page).finish();
}

}  // namespace hydro::history
