#include "hydro/common/config_reader.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <limits>

using hydro::config::Issues;
using hydro::config::ObjectReader;
using nlohmann::json;

TEST(ConfigReader, CommentsAreAllowedAndErrorsHaveLineAndColumn) {
  auto j = hydro::config::parse_json_text("{ // a comment\n \"a\": 1 /* b */ }", "x.json");
  EXPECT_EQ(j["a"], 1);
  try {
    hydro::config::parse_json_text("{\n  \"a\": 1,\n  \"b\" 2\n}", "x.json");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("x.json:3:"), std::string::npos) << e.what();
  }
}

TEST(ConfigReader, ErrorsNameThePath) {
  json j = json::parse(R"({"mix_s": -1, "name": 3, "typo": true, "sub": {"n": "x"}})");
  Issues issues;
  ObjectReader r(&j, "control", issues);
  EXPECT_EQ(r.number("mix_s", 60, 0, 3600), 60);
  EXPECT_EQ(r.string("name", "d"), "d");
  auto sub = r.object("sub");
  sub.number("n", 1, 0, 2);
  sub.finish();
  r.finish();
  ASSERT_EQ(issues.errors().size(), 4u) << issues.str();
  EXPECT_EQ(issues.errors()[0].str(), "control.mix_s: must be within [0, 3600], got -1");
  EXPECT_EQ(issues.errors()[1].str(), "control.name: must be a string, not number");
  EXPECT_EQ(issues.errors()[2].str(), "control.sub.n: must be a number, not string");
  EXPECT_EQ(issues.errors()[3].str(), "control.typo: unknown key");
}

// Overflowing integers are reported as written, not as the int64 they wrap
// or saturate to ("got -9223372036854775808" for 1e308 was a finding).
TEST(ConfigReader, OutOfRangeIntegersAreReportedAsGiven) {
  const json j = json::parse(R"({"a": 1e308, "b": 18446744073709551615, "c": -1e19, "d": 9223372036854775807,
                                 "e": 9.2233720368547758e18, "f": 600000.0, "g": 0})");
  Issues issues;
  ObjectReader r(&j, "", issues);
  constexpr auto kMax = std::numeric_limits<std::int64_t>::max();
  for (const char* key : {"a", "b", "c"}) EXPECT_EQ(r.integer(key, 7, 1, 600000), 7) << key;
  EXPECT_EQ(r.integer("d", 7, 0, kMax), kMax);
  EXPECT_EQ(r.integer("e", 7, 0, kMax), 7);  // 2^63: (double)INT64_MAX rounds up to it
  EXPECT_EQ(r.integer("f", 7, 1, 600000), 600000);
  EXPECT_EQ(r.integer("g", 7, 1, 600000), 7);  // nlohmann holds 0 as unsigned
  ASSERT_EQ(issues.errors().size(), 5u) << issues.str();
  EXPECT_EQ(issues.errors()[0].str(), "a: must be within [1, 600000], got 1e+308");
  EXPECT_EQ(issues.errors()[1].str(), "b: must be within [1, 600000], got 18446744073709551615");
  EXPECT_EQ(issues.errors()[2].str(), "c: must be within [1, 600000], got -1e+19");
  EXPECT_EQ(issues.errors()[3].str(), "e: must be within [0, 9223372036854775807], got 9.223372036854776e+18");
  EXPECT_EQ(issues.errors()[4].str(), "g: must be within [1, 600000], got 0");
}

TEST(ConfigReader, AbsentSectionGivesDefaults) {
  Issues issues;
  ObjectReader r(nullptr, "mqtt", issues);
  EXPECT_FALSE(r.boolean("enabled", false));
  EXPECT_EQ(r.integer("port", 1883, 1, 65535), 1883);
  r.finish();
  EXPECT_TRUE(issues.ok());
}

// Found with the app_request fuzz target (tests/fuzz): converting 1e308 to int64 was
// undefined behaviour (UBSan: float-cast-overflow) and reported
// "got -9223372036854775808"; an unsigned beyond int64 wrapped to -1.
TEST(ConfigReader, IntegerBeyondInt64IsReportedAsGiven) {
  json j = json::parse(
      R"({"a": 1e308, "b": -1e308, "c": 18446744073709551615, "d": 9223372036854775807, "e": 5.0})");
  Issues issues;
  ObjectReader r(&j, "dosing", issues);
  EXPECT_EQ(r.integer("a", 7, 1, 600000), 7);
  EXPECT_EQ(r.integer("b", 7, 1, 600000), 7);
  EXPECT_EQ(r.integer("c", 7, 1, 600000), 7);
  EXPECT_EQ(r.integer("d", 7, 1, std::numeric_limits<std::int64_t>::max()),
            std::numeric_limits<std::int64_t>::max());
  EXPECT_EQ(r.integer("e", 7, 1, 10), 5);
  r.finish();
  ASSERT_EQ(issues.errors().size(), 3u) << issues.str();
  EXPECT_EQ(issues.errors()[0].str(), "dosing.a: must be within [1, 600000], got 1e+308");
  EXPECT_EQ(issues.errors()[1].str(), "dosing.b: must be within [1, 600000], got -1e+308");
  EXPECT_EQ(issues.errors()[2].str(),
            "dosing.c: must be within [1, 600000], got 18446744073709551615");
}

// Issue 20, item 10: `config check` hung on a FIFO or a /dev/zero symlink
// (and hydrod's loop with it on SIGHUP), and a directory read as "invalid
// JSON 1:1". Each is refused by what it is, before a blocking read.
TEST(ConfigReader, OnlyARegularFileOfBoundedSizeIsRead) {
  namespace fs = std::filesystem;
  const fs::path dir =
      fs::temp_directory_path() / ("hydro-config-kinds-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "a-directory");
  ASSERT_EQ(::mkfifo((dir / "fifo").c_str(), 0600), 0);
  fs::create_symlink("/dev/zero", dir / "zero");
  { std::ofstream(dir / "big.json") << std::string(hydro::config::kMaxConfigBytes + 1, ' '); }
  { std::ofstream(dir / "ok.json") << "{\"a\": 1}"; }
  fs::create_symlink(dir / "ok.json", dir / "link.json");
  struct Case {
    const char* name;
    const char* error;
  };
  for (const Case& c : {Case{"a-directory", "is a directory, not a regular file"},
                        Case{"fifo", "is a FIFO, not a regular file"},
                        Case{"zero", "is a character device, not a regular file"},
                        Case{"big.json", "larger than 1048576 bytes"},
                        Case{"missing.json", "cannot open file: No such file"}}) {
    try {
      hydro::config::load_json_file((dir / c.name).string());
      ADD_FAILURE() << c.name << " was read";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(c.error), std::string::npos)
          << c.name << ": " << e.what();
      EXPECT_EQ(std::string(e.what()).find("invalid JSON"), std::string::npos) << e.what();
    }
  }
  EXPECT_EQ(hydro::config::load_json_file((dir / "link.json").string())["a"], 1);
  fs::remove_all(dir);
}
