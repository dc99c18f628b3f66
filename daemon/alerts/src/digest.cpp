#include "hydro/alerts/digest.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>

namespace hydro::alerts {
namespace {

namespace chr = std::chrono;

// The calendar is C++20's: days since the epoch to a date and back.
std::int64_t days_of(const Day& d) {
  return chr::sys_days{chr::year{d.year} / d.month / d.day}.time_since_epoch().count();
}

Day day_of(std::int64_t days) {
  const chr::year_month_day ymd{chr::sys_days{chr::days{days}}};
  return {static_cast<int>(ymd.year()), static_cast<int>(static_cast<unsigned>(ymd.month())),
          static_cast<int>(static_cast<unsigned>(ymd.day()))};
}

std::int64_t floor_div(std::int64_t a, std::int64_t b) {
  return a / b - ((a % b != 0) && ((a < 0) != (b < 0)));
}

std::string fixed(double v, int decimals) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

std::string percent(const std::optional<double>& share) {
  return share ? fixed(*share * 100, 0) + "%" : "no readings";
}

bool inside(double v, double lo, double hi) { return v >= lo && v <= hi; }

}  // namespace

std::string Day::str() const {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02d", year, month, day);
  return buf;
}

Day local_day(std::int64_t wall_ms, std::int64_t utc_offset_s) {
  return day_of(floor_div(floor_div(wall_ms, 1000) + utc_offset_s, 86400));
}

std::int64_t day_start_ms(const Day& d, std::int64_t utc_offset_s) {
  return (days_of(d) * 86400 - utc_offset_s) * 1000;
}

Day previous(const Day& d) { return day_of(days_of(d) - 1); }

DigestSummary summarize(const DigestInput& in) {
  DigestSummary s;
  for (const auto& d : in.doses) {
    auto it = std::find_if(s.pumps.begin(), s.pumps.end(),
                           [&](const PumpTotal& p) { return p.pump == d.pump; });
    if (it == s.pumps.end()) {
      s.pumps.push_back({d.pump, 0, 0, 0.0});
      it = s.pumps.end() - 1;
    }
    ++it->doses;
    it->pulse_ms += d.pulse_ms;
    if (it->volume_ml && d.volume_ml)
      *it->volume_ml += *d.volume_ml;
    else
      it->volume_ml.reset();
  }
  std::size_t ph_n = 0, ph_in = 0, tds_n = 0, tds_in = 0;
  for (const auto& r : in.readings) {
    if (r.ph) {
      ++ph_n;
      ph_in += inside(*r.ph, in.band.ph_min, in.band.ph_max);
    }
    if (r.tds_ppm) {
      ++tds_n;
      tds_in += inside(*r.tds_ppm, in.band.tds_min_ppm, in.band.tds_max_ppm);
    }
  }
  if (ph_n > 0) s.ph_in_band = static_cast<double>(ph_in) / static_cast<double>(ph_n);
  if (tds_n > 0) s.tds_in_band = static_cast<double>(tds_in) / static_cast<double>(tds_n);
  s.readings = in.readings.size();
  return s;
}

std::string digest_key(const Day& day) { return "digest." + day.str(); }

std::string digest_title(const std::string& reservoir, const Day& day) {
  return reservoir + ": daily digest " + day.str();
}

std::string digest_message(const DigestInput& in, const DigestSummary& s) {
  std::string m = "Doses on " + in.day.str() + ":";
  if (s.pumps.empty()) m += " none";
  for (const auto& p : s.pumps) {
    m += "\n  " + p.pump + ": " + std::to_string(p.doses) + (p.doses == 1 ? " dose, " : " doses, ") +
         fixed(static_cast<double>(p.pulse_ms) / 1000.0, 1) + " s";
    m += p.volume_ml ? " (" + fixed(*p.volume_ml, 1) + " mL)" : " (mL not known)";
  }
  m += "\nTime in band (" + fixed(in.band.ph_min, 2) + "-" + fixed(in.band.ph_max, 2) + " pH, " +
       fixed(in.band.tds_min_ppm, 0) + "-" + fixed(in.band.tds_max_ppm, 0) + " ppm): pH " +
       percent(s.ph_in_band) + ", TDS " + percent(s.tds_in_band);
  m += "\nBottles:";
  if (in.bottles.empty()) m += " none stated (hydroctl bottle set PUMP ML)";
  for (const auto& b : in.bottles)
    m += "\n  " + b.pump + ": " + fixed(b.remaining_ml, 0) + " mL left" +
         (b.days_left ? ", " + fixed(*b.days_left, 1) + " days at the recent use" : "");
  return m;
}

bool digest_due(int at_min, const Day& today, int local_minute,
                const std::optional<Day>& last_done) {
  return local_minute >= at_min && (!last_done || !(*last_done == today));
}

}  // namespace hydro::alerts
