#include "options.hpp"

#include <limits>

#include "hydro/common/options.hpp"

namespace hydro::sim {
namespace {

// The rows of mega-sim's command line, writing into `o`.
options::Parser parser(Options& o) {
  options::Parser cli("mega-sim --elf FILE --pty PATH [options]",
                      "Runs the hydro-bridge firmware ELF on a simulated Arduino Mega 2560 wired to\n"
                      "a simulated reservoir. UART0 is a pseudo-terminal at PATH (a symlink).");
  auto& r = o.plant.reservoir;
  auto& s = o.plant.sensors;
  auto& x = o.plant.strengths;
  constexpr double kBig = std::numeric_limits<double>::max();
  cli.value("--elf", "FILE", "firmware ELF (hydro-bridge.elf or hydro-bridge-low.elf)", o.elf).required();
  cli.value("--pty", "PATH", "symlink to create for the serial port", o.pty).required();
  cli.value("--control", "SOCKET", "also accept control connections on this Unix socket", o.control);
  cli.flag("--no-stdin", "do not read control lines from stdin", [&o] { o.read_stdin = false; });
  cli.number("--speed", "X", "X times real time (default 1); 0 = unpaced", o.speed, 0, 1e6);
  cli.flag("--active-low", "relays switch on at a LOW pin (hydro-bridge-low.elf)", o.active_low);
  cli.number("--ph", "P", "initial pH (default 6.0)", o.plant.ph, 0, 14);
  cli.number("--tds-ppm", "T", "initial TDS (default 1000)", o.plant.tds_ppm, 0, 100'000);
  cli.number("--volume-l", "V", "initial volume (default 20)", o.plant.volume_l, 0, kBig);
  cli.number("--temperature-c", "C", "water temperature (default 25)", o.plant.temperature_c, -10, 60);
  cli.number("--mix-tau-s", "S", "bulk-to-probe mixing time constant (default 10)", r.mix_tau_s, 0.01, 3600);
  cli.value("--seed", "N", "noise seed (default 1)", [&o](const std::string& v) {
    o.plant.seed = static_cast<std::uint64_t>(options::parse_integer(v, 0, 9'007'199'254'740'992));
  });
  cli.number("--noise-mv", "M", "Gaussian noise sigma on analog inputs (default 0)", s.adc_noise_mv, 0, 1000);
  cli.number("--noise-echo-us", "U", "Gaussian noise sigma on the sonar echo (default 0)", s.echo_noise_us, 0,
             10'000);
  cli.number("--ph-offset", "O", "SEN0161 offset in pH = 3.5 V + O (default 0)", s.ph_offset, -7, 7);
  cli.number("--ph-slope-pct", "P", "pH electrode slope, % of Nernst about pH 7 (default 100; a worn probe < 85)",
             s.ph_slope_pct, 50, 110);
  cli.number("--uptake-l-per-h", "L", "plant uptake (default 0.03)", r.uptake_l_per_h, 0, 100);
  cli.number("--evaporation-l-per-h", "L", "evaporation (default 0.01)", r.evaporation_l_per_h, 0, 100);
  cli.number("--fresh-ph", "P", "supply water pH (default 7.2)", r.fresh_water.ph, 0, 14);
  cli.number("--fresh-tds-ppm", "T", "supply water TDS (default 120)", r.fresh_water.tds_ppm, 0, 100'000);
  cli.number("--buffer-scale", "X",
             "every buffer total x X, reservoir and supply water\n"
             "(default 1 = the Table II fit; 0 = unbuffered, max 100)",
             x.buffer_scale, 0, 100);
  cli.number("--ph-up-strength", "X", "pH Up bottle x X (default 1; 0.01..100)", x.ph_up_strength, 0.01, 100);
  cli.number("--ph-down-strength", "X", "pH Down bottle x X (default 1; 0.01..100)", x.ph_down_strength, 0.01,
             100);
  cli.number("--ab-strength", "X", "AB concentrate (solids and base) x X (default 1; 0.01..100)", x.ab_strength,
             0.01, 100);
  // A crop cycle (docs/reservoir-model.md, "A crop cycle"): each option
  // turns its part of the model on; none given is the calibrated plant.
  auto& g = r.grow;
  auto crop = [&g]() -> reservoir::Crop& {
    if (!g.crop) g.crop = reservoir::Crop{};
    return *g.crop;
  };
  cli.value("--crop-base-mmol-per-day", "X",
            "crop's ion-uptake base flux (nitrate: > 0, ammonium: < 0),\n"
            "mmol/day, -20000..20000 (default: no crop)",
            [crop](const std::string& v) { crop().base_mmol_per_day = options::parse_number(v, -20'000, 20'000); });
  cli.value("--uptake-ratio", "R",
            "the crop takes solids at R x bulk TDS with its water\n"
            "(the uptake: --uptake-l-per-h); < 1: TDS rises; 0..10",
            [crop](const std::string& v) { crop().uptake_ratio = options::parse_number(v, 0, 10); });
  cli.value("--supply-alkalinity-meq-l", "A",
            "supply water's alkalinity as bicarbonate, meq/L, 0..50\n"
            "(default: it carries the reservoir's own buffer)",
            [&r](const std::string& v) { r.fresh_water.alkalinity_meq_per_l = options::parse_number(v, 0, 50); });
  cli.value("--bottle-ml", "PUMP=ML", "a finite bottle (ph_up, ph_down, ab_mix), 0..1000000 mL;\nrepeatable",
            [&g](const std::string& v) {
              const auto eq = v.find('=');
              if (eq == std::string::npos) throw std::invalid_argument("expected PUMP=ML, got " + v);
              const std::string pump = v.substr(0, eq);
              for (const auto channel : protocol::kChannels)
                if (channel != protocol::Channel::water && protocol::name(channel) == pump) {
                  g.bottle_ml[static_cast<std::size_t>(channel)] = options::parse_number(v.substr(eq + 1), 0, 1e6);
                  return;
                }
              throw std::invalid_argument("PUMP must be ph_up, ph_down or ab_mix, got " + pump);
            });
  cli.number("--ph-offset-drift-per-day", "X", "the pH reading drifts X pH per day of sim time (-1000..1000)",
             g.probe.ph_offset_per_day, -1000, 1000);
  cli.value("--temperature-swing-c", "S",
            "day/night swing of the water about --temperature-c over\n"
            "24 h (0..20); turns the temperature's effect on the pKa,\n"
            "the Nernst slope and the TDS reading on",
            [&g](const std::string& v) {
              g.thermal.swing_c = options::parse_number(v, 0, 20);
              g.thermal.enabled = true;
            });
  cli.epilog("Control: JSON lines on stdin (replies on stdout) and on --control; see README.md.");
  return cli;
}

}  // namespace

std::string usage() {
  Options unused;
  return parser(unused).help();
}

std::optional<Options> parse_options(const std::vector<std::string>& args) {
  Options o;
  if (!parser(o).parse(args)) return std::nullopt;
  return o;
}

}  // namespace hydro::sim
