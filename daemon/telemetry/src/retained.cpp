#include "hydro/telemetry/retained.hpp"

#include "hydro/common/json_text.hpp"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <system_error>

namespace hydro::telemetry {

using nlohmann::json;

std::set<std::string> owned_retained_topics(const MqttConfig& c,
                                            const std::vector<Publication>& discovery) {
  const Topics t(c);
  std::set<std::string> owned = {t.state, t.availability};
  if (!c.homeassistant.enabled) return owned;
  owned.insert(t.ha_dose_amount_state);
  for (const auto& p : discovery)
    if (!p.payload.empty()) owned.insert(p.topic);
  return owned;
}

std::vector<std::string> stale_retained_topics(const std::set<std::string>& before,
                                               const std::set<std::string>& now,
                                               const std::vector<Publication>& cleared_anyway) {
  std::vector<std::string> stale;
  for (const auto& topic : before) {
    if (now.contains(topic)) continue;
    const bool cleared = std::any_of(cleared_anyway.begin(), cleared_anyway.end(), [&](const auto& p) {
      return p.payload.empty() && p.topic == topic;
    });
    if (!cleared) stale.push_back(topic);
  }
  return stale;
}

std::string encode_retained_record(const std::set<std::string>& topics) {
  return json_text::dump({{"retained_topics", topics}}, 1) + "\n";
}

namespace {

// An MQTT topic name we may publish to: 1..65535 bytes, no wildcard, no NUL.
bool publishable_topic(const std::string& t) {
  return !t.empty() && t.size() <= 65535 && t.find_first_of(std::string("+#\0", 3)) == std::string::npos;
}

RetainedRecord bad(std::string why) { return {{}, std::move(why)}; }

}  // namespace

RetainedRecord decode_retained_record(std::string_view text) {
  const auto parsed = json_text::parse(text);
  if (!parsed.ok()) return bad("not valid JSON: " + parsed.error->str());
  const json& v = parsed.value;
  if (!v.is_object() || !v.contains("retained_topics") || !v["retained_topics"].is_array())
    return bad("expected {\"retained_topics\": [...]}");
  const json& list = v["retained_topics"];
  if (list.size() > kMaxRetainedTopics)
    return bad("holds " + std::to_string(list.size()) + " topics; at most " +
               std::to_string(kMaxRetainedTopics) + " are accepted");
  RetainedRecord r;
  for (std::size_t i = 0; i < list.size(); ++i) {
    if (!list[i].is_string() || !publishable_topic(list[i].get<std::string>()))
      return bad("retained_topics[" + std::to_string(i) + "] is not a topic name one can publish to");
    r.topics.insert(list[i].get<std::string>());
  }
  return r;
}

std::filesystem::path retained_record_path(const std::filesystem::path& state_dir) {
  return state_dir / "mqtt-retained.json";
}

RetainedRecord load_retained_record(const std::filesystem::path& file) {
  std::error_code ec;
  if (!std::filesystem::exists(file, ec)) return {};
  const auto size = std::filesystem::file_size(file, ec);
  if (ec) return bad("cannot stat: " + ec.message());
  if (size > kMaxRetainedRecordBytes)
    return bad("is " + std::to_string(size) + " bytes; at most " +
               std::to_string(kMaxRetainedRecordBytes) + " are read");
  std::ifstream in(file, std::ios::binary);
  if (!in) return bad(std::string("cannot read: ") + std::strerror(errno));
  std::ostringstream text;
  text << in.rdbuf();
  return decode_retained_record(text.str());
}

std::string save_retained_record(const std::filesystem::path& file,
                                 const std::set<std::string>& topics) {
  const std::filesystem::path tmp = file.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << encode_retained_record(topics);
    out.flush();
    if (!out) return "cannot write " + tmp.string() + ": " + std::strerror(errno);
  }
  std::error_code ec;
  std::filesystem::rename(tmp, file, ec);
  if (ec) return "cannot rename " + tmp.string() + " to " + file.string() + ": " + ec.message();
  return {};
}

}  // namespace hydro::telemetry
