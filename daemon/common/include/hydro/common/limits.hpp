#pragma once
// Limits that more than one entry point enforces (config file, control socket,
// MQTT/Blynk), defined once so the copies cannot disagree again (the TDS band
// maximum was 5000 ppm in the daemon and 10000 in the MQTT validator).
namespace hydro::limits {

// A band is what the grower targets; the SEN0244 reads 0..2000 ppm, so 5000
// leaves room for other probes without admitting typos like 12000.
inline constexpr double kBandPhMin = 0;
inline constexpr double kBandPhMax = 14;
inline constexpr double kBandTdsMaxPpm = 5000;
// The same bound in EC: 5000 ppm on the smallest scale (500) is 10 mS/cm;
// the ppm bound still applies after the conversion.
inline constexpr double kBandEcMaxMsCm = 10;

// The longest manual pulse any request may ask for (10 min of water); the
// per-pump caps then apply.
inline constexpr int kMaxManualDoseMs = 600000;

// The latest time (Unix seconds, year 5138) a history request may name, and
// the earliest is 0: hydroctl's --since/--until and hydrod's history query
// (`history --until 9999-12-31` passed one and was refused by the other).
inline constexpr long long kMaxHistoryTimeS = 100'000'000'000;

// A dosing bottle's stated size (`bottle set`): a 200 L drum is the most a
// hobby dosing pump draws from; more is a typo (mL taken for L*1000 twice).
inline constexpr double kMaxBottleMl = 200000;

// Reference solutions for `calibrate ... point` (hydroctl had its own 10000).
inline constexpr double kCalPhMax = 14;
inline constexpr double kCalTdsMaxPpm = kBandTdsMaxPpm;

}  // namespace hydro::limits
