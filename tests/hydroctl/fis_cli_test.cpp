// `hydroctl fis ...` through its library entry point, with real files.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <random>

#include "hydro/common/config_reader.hpp"
#include "hydro/fis/fis.hpp"

#include "hydro/cli/fis_cmd.hpp"

namespace {

namespace fs = std::filesystem;
const std::string kPaper = std::string(HYDRO_SOURCE_DIR) + "/config/paper.json";

struct CliRun {
  int code;
  std::string out, err;
};

CliRun run(std::vector<std::string> args, const std::string& stdin_text = "") {
  std::istringstream in(stdin_text);
  std::ostringstream out, err;
  const int code = hydro::fis::cli_main(args, in, out, err);
  return {code, out.str(), err.str()};
}

class TempDir {
 public:
  TempDir() : path_(fs::temp_directory_path() / ("hydro_fis_cli_" + std::to_string(::getpid()))) {
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  [[nodiscard]] std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  fs::path path_;
};

std::string slurp(const std::string& file) {
  std::ifstream f(file);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

TEST(FisCli, EvalText) {
  const CliRun r = run({"eval", "--config", kPaper, "--ph", "4.54", "--tds", "272"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("  ph_up      689.091 ms\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("  ph_down      0.000 ms   (no rule fired)\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("  ab_mix    4358.203 ms\n"), std::string::npos) << r.out;
}

TEST(FisCli, EvalJsonWithExplain) {
  const CliRun r = run({"eval", "--config", kPaper, "--ph", "10.55", "--tds", "324", "--json", "--explain"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_NEAR(j["ph_down_ms"].get<double>(), 1800.944, 5e-4);
  EXPECT_EQ(j["fired"]["ph_up"], false);
  EXPECT_EQ(j["fired"]["ph_down"], true);
  EXPECT_EQ(j["explain"]["rules"].size(), 14u);
  EXPECT_GT(j["explain"]["degrees"]["ph"]["strong_alkaline"].get<double>(), 0.8);
  EXPECT_GT(j["explain"]["outputs"]["ph_down"]["aggregate"].size(), 2u);
  EXPECT_GT(j["explain"]["outputs"]["ph_down"]["area"].get<double>(), 0);
}

TEST(FisCli, EvalTextExplainListsRules) {
  const CliRun r = run({"eval", "--ph", "6", "--tds", "1500", "--explain"});  // built-in default
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("IF ph IS strong_acid AND (tds IS normal OR tds IS high) THEN ph_up IS slow"),
            std::string::npos);
  EXPECT_NE(r.out.find("output ab_mix: clip fast=0.0000 slow=0.0000; no rule fired -> 0 ms"),
            std::string::npos)
      << r.out;
}

TEST(FisCli, Batch) {
  const CliRun r = run({"eval", "--config", kPaper, "--batch"},
                    "ph,tds\n4.54,272\r\n\n# experiment 5\n 10.55 , 324 \n6.0,1200\n");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out,
            "ph,tds,ph_up_ms,ph_down_ms,ab_mix_ms\n"
            "4.54,272,689.090909,0.000000,4358.202694\n"
            "10.55,324,0.000000,1800.943732,4262.410045\n"
            "6.0,1200,0.000000,0.000000,0.000000\n");
  EXPECT_EQ(r.err, "");
}

TEST(FisCli, BatchReportsEveryBadLineAndFails) {
  const CliRun r = run({"eval", "--config", kPaper, "--batch"},
                    "4.54,272\nabc,1\n4.5\n15,300\n5,300,1\n6,-1\n6.35,110\n");
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.out,
            "ph,tds,ph_up_ms,ph_down_ms,ab_mix_ms\n"
            "4.54,272,689.090909,0.000000,4358.202694\n"
            "6.35,110,0.000000,0.000000,4674.747475\n");
  EXPECT_EQ(r.err,
            "line 2: ph 'abc' is not a number: abc,1\n"
            "line 3: expected two fields 'ph,tds': 4.5\n"
            "line 4: ph 15 is outside [0, 14]: 15,300\n"
            "line 5: expected two fields 'ph,tds': 5,300,1\n"
            "line 6: tds -1 is outside [0, 2000]: 6,-1\n"
            "5 bad lines (not evaluated)\n");
}

// The block-wise batch prints exactly what the line-by-line version printed
// (printf "%.6f" of the DosingFis's answer) on enough random readings to span
// many input and output blocks, including a last line without its newline.
TEST(FisCli, BatchIsByteIdenticalToPrintfOnRandomReadings) {
  hydro::config::Issues issues;
  const auto root = hydro::config::load_json_file(kPaper);
  const auto fis = hydro::fis::parse_dosing_fis(&root.at("fis"), "fis", issues);
  ASSERT_TRUE(fis);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> ph(0, 14), tds(0, 2000);
  std::string in = "ph,tds\n", expected = "ph,tds,ph_up_ms,ph_down_ms,ab_mix_ms\n";
  char line[160];
  for (int i = 0; i < 20000; ++i) {
    char a[32], b[32];
    std::snprintf(a, sizeof a, "%.*f", i % 7, ph(rng));
    std::snprintf(b, sizeof b, "%.*f", i % 5, tds(rng));
    in += std::string(a) + (i % 3 ? "," : " , ") + b + (i + 1 < 20000 ? (i % 11 ? "\n" : "\r\n") : "");
    const auto d = (*fis)(std::strtod(a, nullptr), std::strtod(b, nullptr));
    std::snprintf(line, sizeof line, "%s,%s,%.6f,%.6f,%.6f\n", a, b, d.ph_up_ms, d.ph_down_ms, d.ab_mix_ms);
    expected += line;
  }
  ASSERT_GT(in.size(), 4u << 16);  // several of the reader's blocks
  const CliRun r = run({"eval", "--config", kPaper, "--batch"}, in);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  EXPECT_TRUE(r.out == expected) << "first difference at byte "
                                 << std::mismatch(r.out.begin(), r.out.end(), expected.begin(), expected.end()).first -
                                        r.out.begin();
}

TEST(FisCli, SurfaceAndTerms) {
  TempDir dir;
  for (const char* output : {"ph", "ph_up", "ph_down", "ab_mix"}) {
    const CliRun r = run({"surface", "--config", kPaper, "--output", output, "--svg", dir.file("s.svg"),
                       "--csv", dir.file("s.csv"), "--steps", "21"});
    ASSERT_EQ(r.code, 0) << r.err;
    const std::string svg = slurp(dir.file("s.svg"));
    EXPECT_EQ(svg.rfind("<?xml", 0), 0u);
    EXPECT_NE(svg.find("TDS (ppm)"), std::string::npos);
    EXPECT_NE(svg.find("active time (ms)"), std::string::npos);
    const std::string csv = slurp(dir.file("s.csv"));
    EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 21 * 21 + 1);
  }
  EXPECT_NE(slurp(dir.file("s.csv")).find("ph,tds,ab_mix_ms\n0.000000,0.000000,"), std::string::npos);
  const CliRun t = run({"terms", "--config", kPaper, "--svg", dir.file("t.svg")});
  ASSERT_EQ(t.code, 0) << t.err;
  const std::string svg = slurp(dir.file("t.svg"));
  for (const char* name : {"strong_acid", "weak_alkaline", "very_low", "normal", "fast", "slow", "ab_mix"})
    EXPECT_NE(svg.find(name), std::string::npos) << name;
}

TEST(FisCli, Errors) {
  TempDir dir;
  {
    std::ofstream(dir.file("bad.json")) << R"({"fis": {"inputs": [], "outputs": [], "rules": []}})";
    const CliRun r = run({"check", "--config", dir.file("bad.json")});
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.err.find("bad.json: fis.inputs: must list at least one input"), std::string::npos) << r.err;
  }
  {
    std::ofstream(dir.file("nofis.json")) << R"({"serial": {}})";
    const CliRun r = run({"check", "--config", dir.file("nofis.json")});
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.err.find("has no \"fis\" section"), std::string::npos);
  }
  {
    std::ofstream(dir.file("syntax.json")) << "{\n  \"fis\": {,}\n}";
    const CliRun r = run({"check", "--config", dir.file("syntax.json")});
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.err.find("syntax.json:2:"), std::string::npos) << r.err;
  }
  struct Usage {
    std::vector<std::string> args;
    const char* message;
  };
  const Usage usage[] = {
      {{"frobnicate"}, "unknown command 'frobnicate'"},
      {{"eval", "--ph", "4"}, "eval needs --tds (or --batch)"},
      {{"eval", "--ph", "x", "--tds", "1"}, "--ph: 'x' is not a number"},
      {{"eval", "--ph", "20", "--tds", "1"}, "--ph: 20 is outside ph's universe [0, 14]"},
      {{"eval", "--batch", "--ph", "4"}, "--batch reads stdin"},
      {{"eval", "--ph"}, "--ph: missing value"},
      {{"eval", "--ph", "4", "--ph", "5"}, "--ph: given twice"},
      {{"surface", "--svg", "x.svg", "--output", "tds"}, "--output must be ph, ph_up, ph_down or ab_mix"},
      {{"surface", "--svg", "x.svg", "--steps", "1"}, "--steps must be an integer 2..1001"},
      {{"surface"}, "surface needs --svg FILE and/or --csv FILE"},
      {{"terms", "--svg"}, "--svg: missing value"},
      {{"check", "--verbose"}, "unknown option '--verbose'"},
  };
  for (const auto& u : usage) {
    const CliRun r = run(u.args);
    EXPECT_EQ(r.code, 2) << u.message;
    EXPECT_NE(r.err.find(u.message), std::string::npos) << r.err;
  }
  const CliRun w = run({"surface", "--svg", "/nonexistent-dir/x.svg"});
  EXPECT_EQ(w.code, 1);
  EXPECT_NE(w.err.find("/nonexistent-dir/x.svg: cannot write file"), std::string::npos);
}

TEST(FisCli, CheckAndHelp) {
  const CliRun r = run({"check", "--config", kPaper});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("ok, 2 inputs, 3 outputs, 14 rules"), std::string::npos);
  EXPECT_EQ(run({"--help"}).code, 0);
  EXPECT_EQ(run({}).code, 2);
}

}  // namespace

namespace {
// `hydroctl fis --help` and each subcommand's own --help come from one list:
// every subcommand's synopsis there is the first line of its own help.
TEST(FisCli, OverallHelpListsEverySubcommandAsItsOwnHelpDoes) {
  const CliRun all = run({"--help"});
  ASSERT_EQ(all.code, 0);
  for (const char* cmd : {"eval", "surface", "terms", "check", "tune"}) {
    SCOPED_TRACE(cmd);
    const CliRun own = run({cmd, "--help"});
    ASSERT_EQ(own.code, 0) << own.err;
    const std::string first =
        own.out.substr(0, own.out.find('\n'));  // "usage: hydroctl fis eval ..."
    const std::string synopsis = first.substr(first.find(cmd));
    EXPECT_NE(all.out.find("\n  " + synopsis + "\n"), std::string::npos)
        << all.out << "\nwants: " << synopsis;
  }
  const CliRun bad = run({"frobnicate"});
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("unknown command 'frobnicate'"), std::string::npos);
  EXPECT_NE(bad.err.find(all.out), std::string::npos) << "a usage error prints the same usage";
}
}  // namespace
