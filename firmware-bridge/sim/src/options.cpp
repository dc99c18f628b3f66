#include "options.hpp"

#include <charconv>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <stdexcept>

namespace hydro::sim {

const char* usage() {
  return R"(usage: mega-sim --elf FILE --pty PATH [options]
Runs the hydro-bridge firmware ELF on a simulated Arduino Mega 2560 wired to
a simulated reservoir. UART0 is a pseudo-terminal at PATH (a symlink).

  --elf FILE               firmware ELF (hydro-bridge.elf or hydro-bridge-low.elf)
  --pty PATH               symlink to create for the serial port
  --control SOCKET         also accept control connections on this Unix socket
  --no-stdin               do not read control lines from stdin
  --speed X                X times real time (default 1); 0 = unpaced
  --active-low             relays switch on at a LOW pin (hydro-bridge-low.elf)
  --ph P                   initial pH (default 6.0)
  --tds-ppm T              initial TDS (default 1000)
  --volume-l V             initial volume (default 20)
  --temperature-c C        water temperature (default 25)
  --mix-tau-s S            bulk-to-probe mixing time constant (default 10)
  --seed N                 noise seed (default 1)
  --noise-mv M             Gaussian noise sigma on analog inputs (default 0)
  --noise-echo-us U        Gaussian noise sigma on the sonar echo (default 0)
  --ph-offset O            SEN0161 offset in pH = 3.5 V + O (default 0)
  --uptake-l-per-h L       plant uptake (default 0.03)
  --evaporation-l-per-h L  evaporation (default 0.01)
  --fresh-ph P             supply water pH (default 7.2)
  --fresh-tds-ppm T        supply water TDS (default 120)
  --buffer-scale X         every buffer total x X, reservoir and supply water
                           (default 1 = the Table II fit; 0 = unbuffered, max 100)
  --ph-up-strength X       pH Up bottle x X (default 1; 0.01..100)
  --ph-down-strength X     pH Down bottle x X (default 1; 0.01..100)
  --ab-strength X          AB concentrate (solids and base) x X (default 1; 0.01..100)
  --help                   this text
Control: JSON lines on stdin (replies on stdout) and on --control; see README.md.
)";
}

namespace {

double parse_number(const std::string& option, const std::string& text, double min, double max) {
  double value = 0.0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (ec != std::errc{} || ptr != end || !std::isfinite(value))
    throw std::invalid_argument(option + ": expected a number, got '" + text + "'");
  if (value < min || value > max)
    throw std::invalid_argument(option + ": must be within " + std::to_string(min) + ".." + std::to_string(max) +
                                ", got " + text);
  return value;
}

}  // namespace

std::optional<Options> parse_options(const std::vector<std::string>& args) {
  Options o;
  auto& r = o.plant.reservoir;
  auto& s = o.plant.sensors;
  auto& x = o.plant.strengths;
  constexpr double kBig = std::numeric_limits<double>::max();
  const std::map<std::string, std::function<void(const std::string&, const std::string&)>> with_value = {
      {"--elf", [&](const std::string&, const std::string& v) { o.elf = v; }},
      {"--pty", [&](const std::string&, const std::string& v) { o.pty = v; }},
      {"--control", [&](const std::string&, const std::string& v) { o.control = v; }},
      {"--speed", [&](const std::string& k, const std::string& v) { o.speed = parse_number(k, v, 0, 1e6); }},
      {"--ph", [&](const std::string& k, const std::string& v) { o.plant.ph = parse_number(k, v, 0, 14); }},
      {"--tds-ppm",
       [&](const std::string& k, const std::string& v) { o.plant.tds_ppm = parse_number(k, v, 0, 100'000); }},
      {"--volume-l", [&](const std::string& k, const std::string& v) { o.plant.volume_l = parse_number(k, v, 0, kBig); }},
      {"--temperature-c",
       [&](const std::string& k, const std::string& v) { o.plant.temperature_c = parse_number(k, v, -10, 60); }},
      {"--mix-tau-s", [&](const std::string& k, const std::string& v) { r.mix_tau_s = parse_number(k, v, 0.01, 3600); }},
      {"--seed",
       [&](const std::string& k, const std::string& v) {
         o.plant.seed = static_cast<std::uint64_t>(parse_number(k, v, 0, 9.007199254740992e15));
       }},
      {"--noise-mv", [&](const std::string& k, const std::string& v) { s.adc_noise_mv = parse_number(k, v, 0, 1000); }},
      {"--noise-echo-us",
       [&](const std::string& k, const std::string& v) { s.echo_noise_us = parse_number(k, v, 0, 10'000); }},
      {"--ph-offset", [&](const std::string& k, const std::string& v) { s.ph_offset = parse_number(k, v, -7, 7); }},
      {"--uptake-l-per-h",
       [&](const std::string& k, const std::string& v) { r.uptake_l_per_h = parse_number(k, v, 0, 100); }},
      {"--evaporation-l-per-h",
       [&](const std::string& k, const std::string& v) { r.evaporation_l_per_h = parse_number(k, v, 0, 100); }},
      {"--fresh-ph", [&](const std::string& k, const std::string& v) { r.fresh_water.ph = parse_number(k, v, 0, 14); }},
      {"--fresh-tds-ppm",
       [&](const std::string& k, const std::string& v) { r.fresh_water.tds_ppm = parse_number(k, v, 0, 100'000); }},
      {"--buffer-scale", [&](const std::string& k, const std::string& v) { x.buffer_scale = parse_number(k, v, 0, 100); }},
      {"--ph-up-strength",
       [&](const std::string& k, const std::string& v) { x.ph_up_strength = parse_number(k, v, 0.01, 100); }},
      {"--ph-down-strength",
       [&](const std::string& k, const std::string& v) { x.ph_down_strength = parse_number(k, v, 0.01, 100); }},
      {"--ab-strength", [&](const std::string& k, const std::string& v) { x.ab_strength = parse_number(k, v, 0.01, 100); }},
  };
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--help" || a == "-h") return std::nullopt;
    if (a == "--active-low") {
      o.active_low = true;
      continue;
    }
    if (a == "--no-stdin") {
      o.read_stdin = false;
      continue;
    }
    const auto it = with_value.find(a);
    if (it == with_value.end()) throw std::invalid_argument("unknown option '" + a + "' (see --help)");
    if (i + 1 >= args.size()) throw std::invalid_argument(a + ": missing value");
    it->second(a, args[++i]);
  }
  if (o.elf.empty()) throw std::invalid_argument("--elf is required");
  if (o.pty.empty()) throw std::invalid_argument("--pty is required");
  return o;
}

}  // namespace hydro::sim
