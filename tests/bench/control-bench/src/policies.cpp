// Policies: a config file with overrides, and either its FIS or one of the
// baseline dose rules people use instead of a fuzzy controller.
#include <algorithm>
#include <stdexcept>

#include "hydro/bench/bench.hpp"
#include "hydro/common/config_reader.hpp"

namespace hydro::bench {

namespace {

using core::FisOutput;

double centre(double lo, double hi) { return (lo + hi) / 2.0; }

// Bluelab-style: a fixed small pulse whenever the reading is out of band, then
// the wait (the mixing wait every policy shares).
class FixedPulse final : public DoseRule {
 public:
  FixedPulse(const core::Band& band, double ph_ms, double ab_ms) : band_(band), ph_ms_(ph_ms), ab_ms_(ab_ms) {}
  FisOutput dose(double ph, double tds_ppm) override {
    FisOutput o;
    if (ph < band_.ph_min) o.ph_up_ms = ph_ms_, o.ph_up_fired = true;
    if (ph > band_.ph_max) o.ph_down_ms = ph_ms_, o.ph_down_fired = true;
    if (tds_ppm < band_.tds_min_ppm) o.ab_mix_ms = ab_ms_, o.ab_mix_fired = true;
    return o;
  }

 private:
  core::Band band_;
  double ph_ms_, ab_ms_;
};

// Mycodo-style: dose = k x error from the setpoint (the band centre), only
// outside the band (Mycodo's PID "band" option).
class Proportional final : public DoseRule {
 public:
  Proportional(const core::Band& band, double ms_per_ph, double ms_per_ppm)
      : band_(band), ms_per_ph_(ms_per_ph), ms_per_ppm_(ms_per_ppm) {}
  FisOutput dose(double ph, double tds_ppm) override {
    FisOutput o;
    const double ph_error = centre(band_.ph_min, band_.ph_max) - ph;
    if (ph < band_.ph_min) o.ph_up_ms = ms_per_ph_ * ph_error, o.ph_up_fired = true;
    if (ph > band_.ph_max) o.ph_down_ms = -ms_per_ph_ * ph_error, o.ph_down_fired = true;
    if (tds_ppm < band_.tds_min_ppm) {
      o.ab_mix_ms = ms_per_ppm_ * (centre(band_.tds_min_ppm, band_.tds_max_ppm) - tds_ppm);
      o.ab_mix_fired = true;
    }
    return o;
  }

 private:
  core::Band band_;
  double ms_per_ph_, ms_per_ppm_;
};

// Mycodo-style PID with integral action (Mycodo's PID controller with a
// band): the output is kp x error + ki x the sum of the errors at every
// decision, in band or out (it keeps integrating while the band gate holds
// the pumps); it doses only outside the band, on the side the output says.
// The integral is clamped (Mycodo's integrator limits) so a long stay on
// one side cannot wind it up beyond integral_max_ms. Decisions come every
// recheck_s or after each mixing wait, so ki is per decision.
class Pid final : public DoseRule {
 public:
  struct Gains {
    double kp, ki, max_ms;
  };
  Pid(const core::Band& band, Gains ph, Gains ab) : band_(band), ph_(ph), ab_(ab) {}
  FisOutput dose(double ph, double tds_ppm) override {
    FisOutput o;
    const double ph_out = step(ph_, ph_sum_, centre(band_.ph_min, band_.ph_max) - ph);
    if (ph < band_.ph_min && ph_out > 0) o.ph_up_ms = ph_out, o.ph_up_fired = true;
    if (ph > band_.ph_max && ph_out < 0) o.ph_down_ms = -ph_out, o.ph_down_fired = true;
    const double ab_out = step(ab_, ab_sum_, centre(band_.tds_min_ppm, band_.tds_max_ppm) - tds_ppm);
    if (tds_ppm < band_.tds_min_ppm && ab_out > 0) o.ab_mix_ms = ab_out, o.ab_mix_fired = true;
    return o;
  }

 private:
  static double step(const Gains& g, double& sum, double error) {
    const double limit = g.ki > 0 ? g.max_ms / g.ki : 0.0;
    sum = std::clamp(sum + error, -limit, limit);
    return g.kp * error + g.ki * sum;
  }
  core::Band band_;
  Gains ph_, ab_;
  double ph_sum_ = 0.0, ab_sum_ = 0.0;
};

// reef-pi-style: the doser's relay goes on when the reading crosses the
// band's edge and stays on until it is back past the edge by the hysteresis;
// on, it would run until the next check, which the per-dose cap ends. Inside
// the band hydroctl's band gate stops it anyway, so in practice the off point
// is the edge and the hysteresis only keeps it from chattering there.
class OnOff final : public DoseRule {
 public:
  OnOff(const core::Band& band, double hysteresis_ph, double hysteresis_ppm, double ph_on_ms, double ab_on_ms)
      : band_(band), h_ph_(hysteresis_ph), h_ppm_(hysteresis_ppm), ph_on_ms_(ph_on_ms), ab_on_ms_(ab_on_ms) {}
  FisOutput dose(double ph, double tds_ppm) override {
    up_ = ph < band_.ph_min || (up_ && ph < band_.ph_min + h_ph_);
    down_ = ph > band_.ph_max || (down_ && ph > band_.ph_max - h_ph_);
    ab_ = tds_ppm < band_.tds_min_ppm || (ab_ && tds_ppm < band_.tds_min_ppm + h_ppm_);
    FisOutput o;
    if (up_) o.ph_up_ms = ph_on_ms_, o.ph_up_fired = true;
    if (down_) o.ph_down_ms = ph_on_ms_, o.ph_down_fired = true;
    if (ab_) o.ab_mix_ms = ab_on_ms_, o.ab_mix_fired = true;
    return o;
  }

 private:
  core::Band band_;
  double h_ph_, h_ppm_, ph_on_ms_, ab_on_ms_;
  bool up_ = false, down_ = false, ab_ = false;
};

// Checks the rule's parameters the way config files are checked.
void check_rule(const nlohmann::json& rule, const std::string& path) {
  config::Issues issues;
  config::ObjectReader r(&rule, path, issues);
  const auto kind = r.choice("kind", "", {"fixed_pulse", "proportional", "pid", "on_off"});
  if (kind == "fixed_pulse") {
    (void)r.required_number("ph_ms", 1, 3000);
    (void)r.required_number("ab_ms", 1, 8000);
  } else if (kind == "proportional") {
    (void)r.required_number("ph_ms_per_ph", 1, 10000);
    (void)r.required_number("ab_ms_per_ppm", 0.01, 100);
  } else if (kind == "pid") {
    (void)r.required_number("ph_ms_per_ph", 1, 10000);
    (void)r.required_number("ph_ki_ms_per_ph", 0, 10000);
    (void)r.required_number("ab_ms_per_ppm", 0.01, 100);
    (void)r.required_number("ab_ki_ms_per_ppm", 0, 100);
    (void)r.required_number("integral_max_ms", 0, 10000);
  } else if (kind == "on_off") {
    (void)r.required_number("hysteresis_ph", 0, 2);
    (void)r.required_number("hysteresis_ppm", 0, 500);
  }
  r.finish();
  if (!issues.ok()) throw std::runtime_error(issues.str());
}

std::shared_ptr<DoseRule> make_rule(const nlohmann::json& rule, const core::ControllerConfig& c) {
  const core::Band& band = c.control.band;
  const std::string kind = rule.at("kind");
  if (kind == "fixed_pulse") return std::make_shared<FixedPulse>(band, rule.at("ph_ms").get<double>(), rule.at("ab_ms").get<double>());
  if (kind == "proportional")
    return std::make_shared<Proportional>(band, rule.at("ph_ms_per_ph").get<double>(),
                                          rule.at("ab_ms_per_ppm").get<double>());
  if (kind == "pid") {
    const double max_ms = rule.at("integral_max_ms").get<double>();
    return std::make_shared<Pid>(
        band, Pid::Gains{rule.at("ph_ms_per_ph").get<double>(), rule.at("ph_ki_ms_per_ph").get<double>(), max_ms},
        Pid::Gains{rule.at("ab_ms_per_ppm").get<double>(), rule.at("ab_ki_ms_per_ppm").get<double>(), max_ms});
  }
  const auto& pumps = c.dosing.pumps;
  return std::make_shared<OnOff>(band, rule.at("hysteresis_ph").get<double>(),
                                 rule.at("hysteresis_ppm").get<double>(),
                                 std::min(pumps[core::index(core::Pump::ph_up)].max_dose_ms,
                                          pumps[core::index(core::Pump::ph_down)].max_dose_ms),
                                 pumps[core::index(core::Pump::ab_mix)].max_dose_ms);
}

}  // namespace

std::vector<PolicySpec> load_policies(const std::string& file) {
  const auto json = config::load_json_file(file);
  if (!json.is_object() || !json.contains("policies") || !json["policies"].is_array())
    throw std::runtime_error(file + ": expected {\"policies\": [...]}");
  std::vector<PolicySpec> out;
  for (std::size_t i = 0; i < json["policies"].size(); ++i) {
    const auto& p = json["policies"][i];
    const std::string path = "policies[" + std::to_string(i) + "]";
    config::Issues issues;
    config::ObjectReader r(&p, path, issues);
    PolicySpec s;
    s.name = r.required_string("name");
    s.description = r.string("description", "");
    s.config = r.required_string("config");
    if (const auto* o = r.raw("overrides")) s.overrides = *o;
    (void)r.object("overrides");
    if (const auto* rule = r.raw("rule")) s.rule = *rule;
    (void)r.object("rule");
    if (r.raw("bottles_stated")) {
      auto b = r.object("bottles_stated");
      s.bottles_stated_spread = b.required_number("spread", 1.01, 16);
      b.finish();
    }
    r.finish();
    if (!issues.ok()) throw std::runtime_error(file + ": " + issues.str());
    if (!s.rule.is_null()) check_rule(s.rule, path + ".rule");
    for (const auto& other : out)
      if (other.name == s.name) throw std::runtime_error(file + ": " + path + ": duplicate name " + s.name);
    out.push_back(std::move(s));
  }
  return out;
}

Policy prepare_policy(const PolicySpec& spec, const std::string& source_root, double volume_l) {
  Policy p;
  p.spec = spec;
  nlohmann::json json;
  try {
    json = config::load_json_file(source_root + "/" + spec.config);
  } catch (const std::runtime_error& e) {
    p.unavailable = e.what();
    return p;
  }
  if (!spec.overrides.is_null()) json.merge_patch(spec.overrides);
  // There is no serial link here; a config written for the FIS alone
  // (config/paper.json) names no port.
  if (!json.contains("serial")) json["serial"] = {{"port", "/dev/null"}};
  // The grower sets the level control to the tank they have, with the shipped
  // margins (19 / 20 / 24 L); the bucket holds 25 L.
  const double target = std::min(volume_l, 24.0);
  json.merge_patch(
      {{"level", {{"low_l", target - 1.0}, {"target_l", target}, {"high_l", std::min(target + 4.0, 25.0)}}}});
  config::Issues issues;
  p.config = app::parse_config(json, issues);
  if (!p.config) p.unavailable = issues.str();
  return p;
}

core::FisFunction Policy::dose_function() const {
  if (!config) throw std::logic_error("policy " + spec.name + " is unavailable");
  if (!spec.rule.is_null()) {
    auto rule = make_rule(spec.rule, config->controller);
    return [rule](double ph, double tds_ppm) { return rule->dose(ph, tds_ppm); };
  }
  return [fis = config->fis](double ph, double tds_ppm) {
    const auto d = (*fis)(ph, tds_ppm);
    return core::FisOutput{d.ph_up_ms, d.ph_down_ms, d.ab_mix_ms, d.ph_up_fired, d.ph_down_fired, d.ab_mix_fired};
  };
}

}  // namespace hydro::bench
