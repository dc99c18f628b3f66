#include "hydro/cli/fis_cmd.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>

#include "fis_batch.hpp"
#include "fis_plots.hpp"
#include "fis_tune.hpp"
#include "hydro/common/config_reader.hpp"
#include "hydro/common/options.hpp"
#include "hydro/fis/fis.hpp"

namespace hydro::fis {
namespace {

using nlohmann::json;

// The subcommands: the one list that `hydroctl fis --help` and each
// subcommand's --help are made from.
struct FisCommand {
  const char* name;
  const char* synopsis;  // after "hydroctl fis "
  const char* summary;
};
constexpr FisCommand kFisCommands[] = {
    {"eval", "eval --ph X --tds PPM [--explain] [--json] [--config FILE] | --batch",
     "The three pump active times for one reading, or for each line of stdin."},
    {"surface",
     "surface [--output ph|ph_up|ph_down|ab_mix] [--svg FILE] [--csv FILE] [--steps N]\n"
     "       [--config FILE]",
     "The control surface over the pH x TDS universe."},
    {"terms", "terms --svg FILE [--config FILE]", "The membership functions of every variable."},
    {"check", "check [--config FILE]", "Validates the config and summarises it."},
    {"tune", "tune --history DB [--config FILE] [--out FILE]",
     "Fits the reservoir to a hydrod history file's doses, then the pH outputs'\n"
     "breakpoints so that the plain FIS reaches the band in the fewest cycles\n"
     "without crossing it; prints before/after figures on the fitted plant."},
};

std::string indented(std::string text, std::size_t by) {
  text.insert(0, by, ' ');
  for (auto nl = text.find('\n'); nl != std::string::npos; nl = text.find('\n', nl + 1))
    text.insert(nl + 1, by, ' ');
  return text;
}

std::string usage() {
  std::string out = "usage: hydroctl fis <command> [options]\n\n";
  for (const FisCommand& c : kFisCommands)
    out += indented(c.synopsis, 2) + "\n" + indented(c.summary, 8) + "\n";
  return out +
         "\n--config FILE reads the file's \"fis\" section; without it the built-in\n"
         "default (config/hydroctl.json) is used. 'hydroctl fis <command> --help'\n"
         "lists a command's options.\n";
}

struct Usage : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// What the subcommands' options gave.
struct FisArgs {
  std::optional<std::string> config, ph, tds, output, svg, csv, steps, history, out_file;
  bool explain = false, json = false, batch = false;
};

// The parser of subcommand `cmd`, writing into `a`; nullopt for no such
// command. Each option may be given once: a second --ph is a mistake, not
// an override.
std::optional<options::Parser> parser_for(const std::string& cmd, FisArgs& a) {
  const auto c = std::find_if(std::begin(kFisCommands), std::end(kFisCommands),
                              [&](const FisCommand& f) { return cmd == f.name; });
  if (c == std::end(kFisCommands)) return std::nullopt;
  const auto once = [](std::optional<std::string>& target) {
    return [&target](const std::string& v) {
      if (target) throw std::invalid_argument("given twice");
      target = v;
    };
  };
  options::Parser p("hydroctl fis " + std::string(c->synopsis), c->summary);
  p.value("--config", "FILE",
          cmd == "tune" ? "the whole config the history was recorded with\n"
                          "(default /etc/hydroctl/hydroctl.json)"
                        : "read the file's \"fis\" section (default: the built-in\n"
                          "config/hydroctl.json)",
          once(a.config));
  if (cmd == "eval") {
    p.value("--ph", "X", "the pH reading", once(a.ph));
    p.value("--tds", "PPM", "the TDS reading", once(a.tds));
    p.flag("--explain", "degrees, rule strengths and the aggregate", a.explain);
    p.flag("--json", "as JSON", a.json);
    p.flag("--batch",
           "CSV 'ph,tds' lines on stdin (header and '#' comment lines\noptional), CSV "
           "'ph,tds,ph_up_ms,ph_down_ms,ab_mix_ms' on stdout",
           a.batch);
  } else if (cmd == "surface") {
    p.value("--output", "NAME", "ph (default: the net pH dose), ph_up, ph_down or ab_mix",
            once(a.output));
    p.value("--svg", "FILE", "write the surface as SVG", once(a.svg));
    p.value("--csv", "FILE", "write it as CSV", once(a.csv));
    p.value("--steps", "N", "points per axis, 2..1001 (default 101)", once(a.steps));
  } else if (cmd == "terms") {
    p.value("--svg", "FILE", "write the plot here", once(a.svg));
  } else if (cmd == "tune") {
    p.value("--history", "DB", "a hydrod history database (its recorded doses and responses)",
            once(a.history));
    p.value("--out", "FILE", "write the tuned config to FILE", once(a.out_file));
  }
  return p;
}

std::optional<double> parse_number(const std::string& s) {
  double v = 0;
  const char* end = s.data() + s.size();
  auto [p, ec] = std::from_chars(s.data(), end, v);
  if (ec != std::errc() || p != end || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::string fixed(double v, int decimals, int width = 0) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%*.*f", width, decimals, v);
  return buf;
}
std::string shortest(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

struct Loaded {
  DosingFis fis;
  std::string source;
};

std::optional<Loaded> load(const FisArgs& o, std::ostream& err) {
  const auto& file = o.config;
  config::Issues issues;
  std::optional<DosingFis> fis;
  const std::string source = file ? *file : "built-in default (config/hydroctl.json)";
  try {
    if (file) {
      const json root = config::load_json_file(*file);
      if (!root.is_object() || !root.contains("fis")) {
        err << *file << ": has no \"fis\" section\n";
        return std::nullopt;
      }
      fis = parse_dosing_fis(&root.at("fis"), "fis", issues);
    } else {
      fis = parse_dosing_fis(nullptr, "fis", issues);
    }
  } catch (const std::exception& e) {
    err << e.what() << '\n';
    return std::nullopt;
  }
  for (const auto& w : issues.warnings()) err << source << ": warning: " << w.str() << '\n';
  for (const auto& e : issues.errors()) err << source << ": " << e.str() << '\n';
  if (!fis) return std::nullopt;
  return Loaded{std::move(*fis), source};
}

double input_value(const std::optional<std::string>& text, const std::string& opt,
                   const Variable& v) {
  if (!text) throw Usage("eval needs " + opt + " (or --batch)");
  const auto x = parse_number(*text);
  if (!x) throw Usage(opt + ": '" + *text + "' is not a number");
  if (*x < v.min || *x > v.max)
    throw Usage(opt + ": " + *text + " is outside " + v.name + "'s universe [" + shortest(v.min) +
                ", " + shortest(v.max) + "]");
  return *x;
}

json explain_json(const Fis& fis, const Explanation& e) {
  json j;
  for (std::size_t i = 0; i < fis.inputs().size(); ++i)
    for (std::size_t t = 0; t < fis.inputs()[i].terms.size(); ++t)
      j["degrees"][fis.inputs()[i].name][fis.inputs()[i].terms[t].name] = e.degrees[i][t];
  j["rules"] = json::array();
  for (std::size_t r = 0; r < fis.rules().size(); ++r)
    j["rules"].push_back({{"rule", fis.rule_text(r)}, {"strength", e.rule_strengths[r]}});
  for (std::size_t o = 0; o < fis.outputs().size(); ++o) {
    const auto& d = e.outputs[o];
    json out{{"area", d.area}, {"centroid", d.centroid}, {"fired", d.fired}};
    for (std::size_t t = 0; t < d.clip.size(); ++t)
      out["clip"][fis.outputs()[o].terms[t].name] = d.clip[t];
    out["aggregate"] = json::array();
    for (const auto& p : d.aggregate) out["aggregate"].push_back({p.x, p.mu});
    j["outputs"][fis.outputs()[o].name] = out;
  }
  return j;
}

void explain_text(const Fis& fis, const Explanation& e, std::ostream& out) {
  out << "\nmembership degrees\n";
  for (std::size_t i = 0; i < fis.inputs().size(); ++i) {
    out << "  " << fis.inputs()[i].name << ':';
    for (std::size_t t = 0; t < fis.inputs()[i].terms.size(); ++t)
      out << ' ' << fis.inputs()[i].terms[t].name << '=' << fixed(e.degrees[i][t], 4);
    out << '\n';
  }
  out << "\nrule strengths\n";
  for (std::size_t r = 0; r < fis.rules().size(); ++r)
    out << "  " << (r < 9 ? " " : "") << r + 1 << "  " << fixed(e.rule_strengths[r], 4) << "  "
        << fis.rule_text(r) << '\n';
  for (std::size_t o = 0; o < fis.outputs().size(); ++o) {
    const auto& d = e.outputs[o];
    const auto& v = fis.outputs()[o];
    out << "\noutput " << v.name << ": clip";
    for (std::size_t t = 0; t < d.clip.size(); ++t)
      out << ' ' << v.terms[t].name << '=' << fixed(d.clip[t], 4);
    if (!d.fired) {
      out << "; no rule fired -> 0 " << v.unit << '\n';
      continue;
    }
    out << "; area " << fixed(d.area, 6) << "; centroid " << fixed(d.centroid, 6) << ' ' << v.unit
        << "\n  aggregate breakpoints (x, mu):";
    for (const auto& p : d.aggregate) out << " (" << shortest(p.x) << ", " << fixed(p.mu, 4) << ')';
    out << '\n';
  }
}

int cmd_eval_one(const Loaded& l, const FisArgs& o, std::ostream& out) {
  const Fis& fis = l.fis.fis();
  const double ph = input_value(o.ph, "--ph", fis.inputs()[l.fis.ph_input()]);
  const double tds = input_value(o.tds, "--tds", fis.inputs()[l.fis.tds_input()]);
  const Dose d = l.fis(ph, tds);
  const auto ex = o.explain ? std::optional(fis.explain(l.fis.inputs(ph, tds))) : std::nullopt;
  if (o.json) {
    json j{{"ph", ph},
           {"tds_ppm", tds},
           {"ph_up_ms", d.ph_up_ms},
           {"ph_down_ms", d.ph_down_ms},
           {"ab_mix_ms", d.ab_mix_ms},
           {"fired",
            {{"ph_up", d.ph_up_fired}, {"ph_down", d.ph_down_fired}, {"ab_mix", d.ab_mix_fired}}}};
    if (ex) j["explain"] = explain_json(fis, *ex);
    out << j.dump(2) << '\n';
    return 0;
  }
  out << "pH " << shortest(ph) << ", TDS " << shortest(tds) << " ppm\n";
  const std::pair<const char*, std::pair<double, bool>> rows[] = {
      {"ph_up  ", {d.ph_up_ms, d.ph_up_fired}},
      {"ph_down", {d.ph_down_ms, d.ph_down_fired}},
      {"ab_mix ", {d.ab_mix_ms, d.ab_mix_fired}}};
  for (const auto& [name, v] : rows)
    out << "  " << name << ' ' << fixed(v.first, 3, 10) << " ms"
        << (v.second ? "" : "   (no rule fired)") << '\n';
  if (ex) explain_text(fis, *ex, out);
  return 0;
}

bool write_file(const std::string& path, const std::string& text, std::ostream& err) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f << text;
  f.close();
  if (!f) {
    err << path << ": cannot write file\n";
    return false;
  }
  return true;
}

int cmd_surface(const Loaded& l, const FisArgs& o, std::ostream& out, std::ostream& err) {
  static const std::map<std::string, SurfaceOutput> outputs{{"ph", SurfaceOutput::ph},
                                                            {"ph_up", SurfaceOutput::ph_up},
                                                            {"ph_down", SurfaceOutput::ph_down},
                                                            {"ab_mix", SurfaceOutput::ab_mix}};
  const std::string name = o.output.value_or("ph");
  const auto it = outputs.find(name);
  if (it == outputs.end())
    throw Usage("--output must be ph, ph_up, ph_down or ab_mix, got '" + name + "'");
  std::size_t steps = 101;
  if (const auto& s = o.steps) {
    const auto v = parse_number(*s);
    if (!v || *v != std::floor(*v) || *v < 2 || *v > 1001)
      throw Usage("--steps must be an integer 2..1001");
    steps = static_cast<std::size_t>(*v);
  }
  const auto &svg = o.svg, &csv = o.csv;
  if (!svg && !csv) throw Usage("surface needs --svg FILE and/or --csv FILE");
  const SurfaceGrid grid = sample_surface(l.fis, steps);
  if (svg && !write_file(*svg, surface_svg(l.fis, grid, it->second, l.source), err)) return 1;
  if (csv && !write_file(*csv, surface_csv(grid, it->second), err)) return 1;
  out << "wrote " << (svg ? *svg : "") << (svg && csv ? " and " : "") << (csv ? *csv : "") << " ("
      << steps << " x " << steps << " points)\n";
  return 0;
}

int cmd_terms(const Loaded& l, const FisArgs& o, std::ostream& out, std::ostream& err) {
  const auto& svg = o.svg;
  if (!svg) throw Usage("terms needs --svg FILE");
  if (!write_file(*svg, terms_svg(l.fis.fis(), l.source), err)) return 1;
  out << "wrote " << *svg << '\n';
  return 0;
}

int cmd_check(const Loaded& l, std::ostream& out) {
  const Fis& fis = l.fis.fis();
  out << l.source << ": ok, " << fis.inputs().size() << " inputs, " << fis.outputs().size()
      << " outputs, " << fis.rules().size() << " rules\n";
  for (const auto* side : {&fis.inputs(), &fis.outputs()})
    for (const auto& v : *side) {
      out << "  " << v.name << " [" << shortest(v.min) << ", " << shortest(v.max) << "] " << v.unit
          << ":";
      for (const auto& t : v.terms) out << ' ' << t.name;
      out << '\n';
    }
  return 0;
}

}  // namespace

int cli_main(const std::vector<std::string>& args, std::istream& in, std::ostream& out,
             std::ostream& err) {
  if (args.empty()) {
    err << usage();
    return 2;
  }
  const std::string& cmd = args[0];
  if (cmd == "--help" || cmd == "-h" || cmd == "help") {
    out << usage();
    return 0;
  }
  try {
    FisArgs o;
    const auto parser = parser_for(cmd, o);
    if (!parser) throw Usage("unknown command '" + cmd + "'");
    try {
      if (!parser->parse({args.begin() + 1, args.end()})) {
        out << parser->help();
        return 0;
      }
    } catch (const options::UsageError& e) {
      throw Usage(e.what());
    }
    if (cmd == "eval" && o.batch && (o.ph || o.tds || o.explain || o.json))
      throw Usage("--batch reads stdin; it takes no --ph, --tds, --explain or --json");
    if (cmd == "tune") {  // reads a whole config, not only its fis section
      if (!o.history) throw Usage("tune needs --history DB");
      return tune::fis_tune({*o.history, o.config, o.out_file}, out, err);
    }
    const auto loaded = load(o, err);
    if (!loaded) return 1;
    if (cmd == "eval")
      return o.batch ? eval_batch(loaded->fis, in, out, err) : cmd_eval_one(*loaded, o, out);
    if (cmd == "surface") return cmd_surface(*loaded, o, out, err);
    if (cmd == "terms") return cmd_terms(*loaded, o, out, err);
    return cmd_check(*loaded, out);
  } catch (const Usage& u) {
    err << "hydroctl fis: " << u.what() << "\n\n" << usage();
    return 2;
  }
}

std::vector<std::string> subcommands() {
  std::vector<std::string> out;
  for (const FisCommand& c : kFisCommands) out.emplace_back(c.name);
  return out;
}

std::vector<options::Parser::Option> subcommand_options(const std::string& name) {
  FisArgs unused;
  const auto p = parser_for(name, unused);
  return p ? p->options() : std::vector<options::Parser::Option>{};
}

}  // namespace hydro::fis
