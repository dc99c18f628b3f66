#pragma once
// The daily digest (docs/alerts.md "Daily digest"): yesterday's doses and
// chemical per pump, the time pH and TDS spent in the band, and the bottle
// levels, as one info notification a day. Pure: the app reads yesterday's
// rows from the history and hands them over as these structs; when a digest
// is due is decided here from the local time given, so its tests run on a
// virtual clock. Its outbox key is the day ("digest.2026-12-21"), so a
// restart that builds it again does not send it twice.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace hydro::alerts {

// A local calendar day.
struct Day {
  int year = 0, month = 0, day = 0;
  [[nodiscard]] std::string str() const;  // "2026-12-21"
  bool operator==(const Day&) const = default;
};
// The local day at `wall_ms` with the zone's offset then; its start (local
// midnight, at the same offset) in wall ms; the day before.
Day local_day(std::int64_t wall_ms, std::int64_t utc_offset_s);
std::int64_t day_start_ms(const Day& d, std::int64_t utc_offset_s);
Day previous(const Day& d);

struct DigestDose {
  std::string pump;  // "ph_up", "ph_down", "ab_mix", "water"
  int pulse_ms = 0;
  std::optional<double> volume_ml;  // at the pump's calibration; nullopt: not known
};

// A reading (or a bucket's average); nullopt: unknown or faulty.
struct DigestReading {
  std::optional<double> ph, tds_ppm;
};

struct DigestBand {
  double ph_min = 0, ph_max = 0, tds_min_ppm = 0, tds_max_ppm = 0;
};

// A bottle whose size the grower stated (hydroctl bottle set): what the
// doses sent have left of it, and the days that lasts at the recent use.
struct BottleLevel {
  std::string pump;
  double remaining_ml = 0;
  std::optional<double> days_left;
};

struct DigestInput {
  Day day;  // the day reported on (yesterday)
  std::vector<DigestDose> doses;
  std::vector<DigestReading> readings;  // evenly spaced over the day (minute buckets)
  DigestBand band;  // the band in force when the digest is made
  std::vector<BottleLevel> bottles;
};

struct PumpTotal {
  std::string pump;
  int doses = 0;
  std::int64_t pulse_ms = 0;
  std::optional<double> volume_ml;  // nullopt when any of its doses had no volume
};

struct DigestSummary {
  std::vector<PumpTotal> pumps;  // in the order first dosed
  // Share of the readings with a value that were inside the band, 0..1;
  // nullopt without any such reading.
  std::optional<double> ph_in_band, tds_in_band;
  std::size_t readings = 0;
};

DigestSummary summarize(const DigestInput& in);
// The title and text a person reads.
std::string digest_title(const std::string& reservoir, const Day& day);
std::string digest_message(const DigestInput& in, const DigestSummary& s);
std::string digest_key(const Day& day);  // "digest.2026-12-21"

// Whether the digest of yesterday is due at local time (`today`,
// `local_minute`): at or after `at_min`, and not done yet for `today`.
bool digest_due(int at_min, const Day& today, int local_minute,
                const std::optional<Day>& last_done);

}  // namespace hydro::alerts
