#pragma once
// The retained messages hydrod leaves on the broker (state, availability, Home
// Assistant discovery) outlive it. When a later run publishes under another
// device id or discovery prefix, or with discovery off, the old ones would
// stay forever: Home Assistant would keep a dead device with every entity.
// So each run records in its state directory which retained topics it owns,
// and the next run clears (empty retained payload) every recorded topic it no
// longer publishes. The set logic and the record's format are pure; only
// load/save touch the file.
#include "hydro/config/telemetry.hpp"
#include "hydro/telemetry/payloads.hpp"

#include <filesystem>
#include <set>
#include <string>
#include <string_view>
#include <vector>

namespace hydro::telemetry {

// A record holds at most this many topics (ours are about 30) and is at most
// this large, so a damaged or foreign file cannot make hydrod publish without end.
inline constexpr std::size_t kMaxRetainedTopics = 1000;
inline constexpr std::uintmax_t kMaxRetainedRecordBytes = 256 * 1024;

// Retained topics this configuration publishes with content: state and
// availability, and with Home Assistant discovery on, the dose amount state
// and every non-empty config in `discovery`.
std::set<std::string> owned_retained_topics(const MqttConfig& c,
                                            const std::vector<Publication>& discovery);

// Topics of `before` not in `now`, minus `cleared_anyway` (configs that
// ha_discovery already clears, such as command entities with commands off).
std::vector<std::string> stale_retained_topics(const std::set<std::string>& before,
                                               const std::set<std::string>& now,
                                               const std::vector<Publication>& cleared_anyway);

struct RetainedRecord {
  std::set<std::string> topics;
  std::string error;  // why the record could not be read (then topics is empty)
};
// {"retained_topics": ["hydroctl/rack1/state", ...]}
std::string encode_retained_record(const std::set<std::string>& topics);
RetainedRecord decode_retained_record(std::string_view text);

// The record's file in a state directory.
std::filesystem::path retained_record_path(const std::filesystem::path& state_dir);
// A missing file is an empty record (first run, or an older hydrod).
RetainedRecord load_retained_record(const std::filesystem::path& file);
// Written to a temporary file and renamed over, so a crash leaves the old
// record or the new one. Returns an error text, empty on success.
std::string save_retained_record(const std::filesystem::path& file,
                                 const std::set<std::string>& topics);

}  // namespace hydro::telemetry
