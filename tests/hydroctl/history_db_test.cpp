// `hydroctl history --db FILE`: a copied history database read without a
// daemon, printing exactly what the same query through hydrod prints.
#include <filesystem>
#include <set>

#include "history_fixture.hpp"
#include "hydro/core/controller.hpp"

namespace hydro::cli::test {
namespace {

namespace fs = std::filesystem;

std::set<std::string> files_in(const std::string& dir) {
  std::set<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) out.insert(e.path().filename().string());
  return out;
}

struct Output {
  int code = -1;
  std::string out, err, svg;
};

// hydroctl `args` through the socket, or with --db; `svg` is the plot when
// the args write one to {SVG}.
Output run_history(std::vector<std::string> args, const std::string& socket, const std::string& svg_file) {
  for (auto& a : args)
    if (a == "{SVG}") a = svg_file;
  fs::remove(svg_file);
  const auto r = run_cli(args, socket);
  return {r.code, r.out, r.err, fs::exists(svg_file) ? read_file(svg_file) : ""};
}

const std::vector<std::vector<std::string>> kQueries = {
    {"history", "--since", "1h", "--json"},
    {"history", "--since", "1h", "--svg", "{SVG}"},
    {"history", "--since", "3h", "--until", "2024-05-01T11:30:00Z", "--json"},
    {"history", "--since", "2024-05-01T11:10:00Z", "--kinds", "readings,doses,fills", "--bucket", "60", "--json"},
    {"history", "--since", "1h", "--kinds", "doses", "--csv"},
    {"history", "--since", "1h"},
    {"history", "--since", "1h", "--kinds", "readings", "--limit", "7000", "--json"},  // two pages
};

// Through hydrod first, then hydrod stops and its file is copied to another
// directory, as a grower takes it off the Pi.
void same_both_ways(HistoryFixture& f, const std::string& config_file) {
  std::vector<Output> live;
  for (const auto& q : kQueries) live.push_back(run_history(q, f.dir.file("hydrod.sock"), f.dir.file("plot.svg")));
  f.hydrod.reset();
  TempDir laptop;
  const std::string copy = laptop.file("history.sqlite");
  fs::copy_file(f.dir.file("history.sqlite"), copy);
  const std::string original = read_file(copy);
  for (std::size_t i = 0; i < kQueries.size(); ++i) {
    auto args = kQueries[i];
    args.insert(args.end(), {"--db", copy, "--config", config_file});
    // No daemon anywhere: the socket does not exist.
    const Output db = run_history(args, laptop.file("no-hydrod.sock"), f.dir.file("plot.svg"));
    SCOPED_TRACE(kQueries[i][2] + " " + kQueries[i].back());
    ASSERT_EQ(live[i].code, kOk) << live[i].err;
    ASSERT_EQ(db.code, kOk) << db.err;
    EXPECT_TRUE(db.out == live[i].out) << "stdout differs:\n"
                                       << db.out.substr(0, 400) << "\n--\n" << live[i].out.substr(0, 400);
    EXPECT_TRUE(db.svg == live[i].svg) << "the SVG differs";
  }
  EXPECT_FALSE(live[1].svg.empty());
  EXPECT_NE(live[6].out.find("2024-05-01T11:59:50.000Z"), std::string::npos) << "both pages";
  EXPECT_EQ(files_in(laptop.path()), std::set<std::string>{"history.sqlite"})
      << "no -wal or -shm beside the copy";
  EXPECT_TRUE(read_file(copy) == original) << "the copy was not written";
}

std::string write_config(const TempDir& dir, const json& control) {
  const std::string file = dir.file("hydroctl.json");
  std::ofstream(file) << json{{"serial", {{"port", "/dev/ttyACM0"}}}, {"control", control}}.dump(2);
  return file;
}

TEST_F(HistoryFixture, DbPrintsTheSameBytesAsTheDaemonWithTheConfigsBand) {
  // The config hydrod runs with; status reports its band as "config".
  const auto config = write_config(dir, {{"ph_min", 5.6}, {"ph_max", 6.4}, {"tds_min_ppm", 1000},
                                         {"tds_max_ppm", 1350}});
  hydrod->status_band = {{"ph_min", 5.6}, {"ph_max", 6.4}, {"tds_min_ppm", 1000},
                         {"tds_max_ppm", 1350}, {"source", "config"}};
  same_both_ways(*this, config);
}

TEST_F(HistoryFixture, DbPrintsTheSameBytesAsTheDaemonWithTheOperatorsBand) {
  // set_band: the core's saved state carries the band, and it wins over the
  // config's, in hydrod's status and in --db.
  core::PersistentState state;
  state.band = core::Band{5.8, 6.2, 900, 1200};
  store.save_state("core", core::to_json(state));
  hydrod->status_band = {{"ph_min", 5.8}, {"ph_max", 6.2}, {"tds_min_ppm", 900},
                         {"tds_max_ppm", 1200}, {"source", "operator"}};
  same_both_ways(*this, write_config(dir, json::object()));
}

TEST_F(HistoryFixture, DbErrorsNameTheFile) {
  hydrod.reset();
  const auto err_of = [&](std::vector<std::string> args) {
    const auto r = run_cli(args, dir.file("no-hydrod.sock"));
    EXPECT_EQ(r.code, kFailed) << r.out;
    return r.err;
  };
  EXPECT_NE(err_of({"history", "--db", dir.file("nope.sqlite")}).find("nope.sqlite: No such file"),
            std::string::npos);
  std::ofstream(dir.file("notes.txt")) << "not a database\n";
  EXPECT_NE(err_of({"history", "--db", dir.file("notes.txt")}).find("not a database"),
            std::string::npos);
  const auto bad_range = run_cli({"history", "--since", "@-5", "--db", dir.file("history.sqlite")},
                                 dir.file("no-hydrod.sock"));
  EXPECT_EQ(bad_range.code, kUsage);
  EXPECT_NE(bad_range.err.find("outside the history's range"), std::string::npos) << bad_range.err;
  const auto bad_config = err_of({"history", "--svg", dir.file("x.svg"), "--db", dir.file("history.sqlite"),
                                  "--config", dir.file("missing.json")});
  EXPECT_NE(bad_config.find("missing.json"), std::string::npos) << bad_config;
  const auto r = run_cli({"history", "--config", dir.file("x.json")}, dir.file("no-hydrod.sock"));
  EXPECT_EQ(r.code, kUsage);
  EXPECT_NE(r.err.find("--config goes with --db"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace hydro::cli::test
