// The command-line parser of the mains (hydro/common/options.hpp): every form
// it accepts, every error naming what was wrong, and help made from the rows.
#include "hydro/common/options.hpp"

#include <gtest/gtest.h>

#include <ostream>
#include <optional>
#include <string>
#include <vector>

namespace hydro::options {
namespace {

using Args = std::vector<std::string>;

// A program with one row of each kind, and what they received.
struct Program {
  std::string elf;
  std::optional<std::string> control;
  double speed = 1.0;
  bool active_low = false;
  std::vector<std::string> policies;
  std::string input;
  std::vector<std::string> extra;
  Parser cli{"prog --elf FILE [options] [INPUT [MORE...]]", "Does things."};

  explicit Program(bool with_rest = true) {
    cli.value("--elf", "FILE", "firmware ELF", elf).required();
    cli.value("--control", "SOCKET", "control socket\nsecond line", control);
    cli.number("--speed", "X", "X times real time", speed, 0, 100);
    cli.flag("--active-low", "relays on at LOW", active_low);
    cli.value("--policy", "NAME", "repeatable", [this](const std::string& v) { policies.push_back(v); });
    cli.positional("INPUT", "the input", input);
    if (with_rest) cli.rest("MORE", "everything else", [this](const std::string& v) { extra.push_back(v); });
    cli.epilog("Signals: none.");
  }
};

struct Accepted {
  const char* name;
  Args args;
  std::string elf, control, input;
  double speed;
  bool active_low;
  std::vector<std::string> policies, extra;
};
// ctest lists a case by this, not as a dump of its bytes.
void PrintTo(const Accepted& c, std::ostream* os) { *os << c.name; }

class OptionsAccept : public testing::TestWithParam<Accepted> {};

TEST_P(OptionsAccept, FillsTheRows) {
  const auto& c = GetParam();
  Program p;
  ASSERT_TRUE(p.cli.parse(c.args));
  EXPECT_EQ(p.elf, c.elf);
  EXPECT_EQ(p.control.value_or(""), c.control);
  EXPECT_EQ(p.input, c.input);
  EXPECT_DOUBLE_EQ(p.speed, c.speed);
  EXPECT_EQ(p.active_low, c.active_low);
  EXPECT_EQ(p.policies, c.policies);
  EXPECT_EQ(p.extra, c.extra);
}

INSTANTIATE_TEST_SUITE_P(
    Forms, OptionsAccept,
    testing::Values(Accepted{"separate_value", {"--elf", "a.elf"}, "a.elf", "", "", 1.0, false, {}, {}},
                    Accepted{"equals_value", {"--elf=a.elf", "--speed=2.5"}, "a.elf", "", "", 2.5, false, {}, {}},
                    Accepted{"value_with_equals", {"--elf", "a=b"}, "a=b", "", "", 1.0, false, {}, {}},
                    Accepted{"negative_value", {"--control", "-x", "--elf", "e"}, "e", "-x", "", 1.0, false, {}, {}},
                    Accepted{"flag", {"--active-low", "--elf", "e"}, "e", "", "", 1.0, true, {}, {}},
                    Accepted{"last_value_wins", {"--elf", "a", "--elf", "b"}, "b", "", "", 1.0, false, {}, {}},
                    Accepted{"repeated", {"--elf", "e", "--policy", "p1", "--policy", "p2"}, "e", "", "", 1.0,
                             false, {"p1", "p2"}, {}},
                    Accepted{"positionals", {"in", "--elf", "e", "m1", "m2"}, "e", "", "in", 1.0, false, {},
                             {"m1", "m2"}},
                    Accepted{"dash_is_positional", {"--elf", "e", "-"}, "e", "", "-", 1.0, false, {}, {}},
                    Accepted{"double_dash", {"--elf", "e", "--", "--speed", "-h"}, "e", "", "--speed", 1.0,
                             false, {}, {"-h"}}),
    [](const testing::TestParamInfo<Accepted>& i) { return std::string(i.param.name); });

struct Refused {
  const char* name;
  Args args;
  std::string error;  // the whole what()
};
// ctest lists a case by this, not as a dump of its bytes.
void PrintTo(const Refused& c, std::ostream* os) { *os << c.name; }

class OptionsRefuse : public testing::TestWithParam<Refused> {};

TEST_P(OptionsRefuse, NamesWhatIsWrong) {
  Program p(false);
  try {
    (void)p.cli.parse(GetParam().args);
    FAIL() << "accepted";
  } catch (const UsageError& e) {
    EXPECT_EQ(std::string(e.what()), GetParam().error);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Errors, OptionsRefuse,
    testing::Values(Refused{"unknown", {"--elf", "e", "--speed-up", "2"}, "unknown option '--speed-up' (see --help)"},
                    Refused{"unknown_with_value", {"--colour=red"}, "unknown option '--colour' (see --help)"},
                    Refused{"short_unknown", {"-x"}, "unknown option '-x' (see --help)"},
                    Refused{"missing_value", {"--elf"}, "--elf: missing value"},
                    Refused{"flag_with_value", {"--elf", "e", "--active-low=1"}, "--active-low: takes no value"},
                    Refused{"not_a_number", {"--elf", "e", "--speed", "fast"}, "--speed: expected a number, got 'fast'"},
                    Refused{"empty_number", {"--elf", "e", "--speed="}, "--speed: expected a number, got ''"},
                    Refused{"nan", {"--elf", "e", "--speed", "nan"}, "--speed: expected a number, got 'nan'"},
                    Refused{"out_of_range", {"--elf", "e", "--speed", "101"}, "--speed: must be within 0..100, got 101"},
                    Refused{"required", {"--speed", "2"}, "--elf is required"},
                    Refused{"extra_positional", {"--elf", "e", "in", "more"}, "unexpected argument 'more' (see --help)"},
                    Refused{"error_before_help", {"--bogus", "--help"}, "unknown option '--bogus' (see --help)"}),
    [](const testing::TestParamInfo<Refused>& i) { return std::string(i.param.name); });

TEST(Options, HelpStopsParsingAndSkipsRequiredChecks) {
  for (const Args& args : {Args{"--help"}, Args{"-h"}, Args{"--speed", "2", "--help", "--bogus"}}) {
    Program p;
    EXPECT_FALSE(p.cli.parse(args)) << args.front();
  }
}

TEST(Options, HelpListsEveryRowAligned) {
  const std::string help = Program().cli.help();
  EXPECT_EQ(help.rfind("usage: prog --elf FILE [options] [INPUT [MORE...]]\nDoes things.\n\n", 0), 0U) << help;
  // The widest left side is "--control SOCKET" (16): text starts two spaces after it.
  for (const char* row : {"  --elf FILE        firmware ELF\n", "  --control SOCKET  control socket\n",
                          "                    second line\n", "  --speed X         X times real time\n",
                          "  --active-low      relays on at LOW\n", "  --policy NAME     repeatable\n",
                          "  INPUT             the input\n", "  MORE              everything else\n",
                          "  --help            this text\n"})
    EXPECT_NE(help.find(row), std::string::npos) << row << "in\n" << help;
  EXPECT_EQ(help.substr(help.size() - 16), "\nSignals: none.\n");
}

TEST(Options, LongOptionsPutTheirTextOnTheNextLine) {
  Parser cli("p");
  bool seen = false;
  cli.flag("--a-very-long-option-name-indeed", "what it does", seen);
  cli.flag("--b", "short", seen);
  const std::string help = cli.help();
  EXPECT_NE(help.find("  --a-very-long-option-name-indeed\n" + std::string(32, ' ') + "what it does\n"),
            std::string::npos)
      << help;
  EXPECT_NE(help.find("  --b" + std::string(27, ' ') + "short\n"), std::string::npos) << help;
}

TEST(Options, ASetterErrorIsPrefixedWithTheOption) {
  Parser cli("p");
  cli.value("--set", "NAME", "default or regression", [](const std::string& v) {
    if (v != "default") throw std::invalid_argument("default or regression, got " + v);
  });
  EXPECT_TRUE(cli.parse({"--set", "default"}));
  try {
    (void)cli.parse({"--set", "other"});
    FAIL();
  } catch (const UsageError& e) {
    EXPECT_STREQ(e.what(), "--set: default or regression, got other");
  }
}

TEST(Options, BadRowsAreProgrammingErrors) {
  bool b = false;
  std::string s;
  Parser cli("p");
  cli.flag("--x", "", b);
  EXPECT_THROW(cli.flag("--x", "", b), std::logic_error);
  EXPECT_THROW(cli.value("x", "V", "", s), std::logic_error);
  EXPECT_THROW(cli.flag("--help", "", b), std::logic_error);
  EXPECT_THROW(cli.flag("--y", "", b).required(), std::logic_error);
  cli.rest("R", "", [](const std::string&) {});
  EXPECT_THROW(cli.rest("S", "", [](const std::string&) {}), std::logic_error);
}

struct Number {
  const char* name;
  const char* text;
  std::optional<double> value;
};
// ctest lists a case by this, not as a dump of its bytes.
void PrintTo(const Number& c, std::ostream* os) { *os << c.name; }

class OptionsNumber : public testing::TestWithParam<Number> {};

TEST_P(OptionsNumber, ParsesWithinRange) {
  const auto& c = GetParam();
  if (c.value) {
    EXPECT_DOUBLE_EQ(parse_number(c.text, -10, 10), *c.value);
  } else {
    EXPECT_THROW((void)parse_number(c.text, -10, 10), std::invalid_argument);
  }
}

INSTANTIATE_TEST_SUITE_P(Texts, OptionsNumber,
                         testing::Values(Number{"integer", "3", 3.0}, Number{"negative", "-2.5", -2.5},
                                         Number{"exponent", "1e1", 10.0}, Number{"low_edge", "-10", -10.0},
                                         Number{"above", "10.01", std::nullopt}, Number{"empty", "", std::nullopt},
                                         Number{"trailing", "3x", std::nullopt}, Number{"plus", "+3", std::nullopt},
                                         Number{"inf", "inf", std::nullopt}, Number{"space", " 3", std::nullopt}),
                         [](const testing::TestParamInfo<Number>& i) { return std::string(i.param.name); });

// hydroctl's shape: global options (one with a short alias), then a command
// whose own arguments, options included, are left for its parser.
struct Globals {
  std::string socket, instance, command;
  std::vector<std::string> rest;
  Parser cli{"hydroctl [options] COMMAND [ARGS...]"};
  Globals() {
    cli.value("--socket", "PATH", "the socket", socket);
    cli.value("--instance", "NAME", "an instance", instance).alias("-i");
    cli.positional("COMMAND", "what to do", command).required();
    cli.rest("ARGS", "its arguments", [this](const std::string& v) { rest.push_back(v); });
    cli.options_first();
  }
};

TEST(Options, AShortAliasIsTheSameRow) {
  for (const Args& args : {Args{"-i", "east", "status"}, Args{"--instance", "east", "status"},
                           Args{"--instance=east", "status"}}) {
    Globals g;
    ASSERT_TRUE(g.cli.parse(args)) << args.front();
    EXPECT_EQ(g.instance, "east");
    EXPECT_EQ(g.command, "status");
  }
  EXPECT_NE(Globals().cli.help().find("  -i, --instance NAME  an instance\n"), std::string::npos)
      << Globals().cli.help();
  Globals g;
  EXPECT_THROW((void)g.cli.parse({"-i"}), UsageError);
}

TEST(Options, OptionsFirstLeavesTheCommandsOptionsToIt) {
  Globals g;
  ASSERT_TRUE(g.cli.parse({"--socket", "s", "status", "--json", "-i", "x", "--help"}));
  EXPECT_EQ(g.socket, "s");
  EXPECT_EQ(g.instance, "");
  EXPECT_EQ(g.command, "status");
  EXPECT_EQ(g.rest, (Args{"--json", "-i", "x", "--help"}));
  Globals h;
  EXPECT_FALSE(h.cli.parse({"--help", "status"}));  // before the command: the program's help
}

TEST(Options, AnOptionalValueTakesTheNextArgumentUnlessItIsAnOption) {
  struct Case {
    Args args;
    std::optional<std::string> watch;
    bool json;
  };
  const Case cases[] = {{{"--watch"}, "", false},
                        {{"--watch", "5"}, "5", false},
                        {{"--watch=2.5", "--json"}, "2.5", true},
                        {{"--watch", "--json"}, "", true},
                        {{"--json"}, std::nullopt, true}};
  for (const auto& c : cases) {
    std::optional<std::string> watch;
    bool json = false;
    Parser cli("status");
    cli.optional_value("--watch", "S", "every S seconds", [&](const std::string& v) { watch = v; });
    cli.flag("--json", "as JSON", json);
    ASSERT_TRUE(cli.parse(c.args)) << c.args.front();
    EXPECT_EQ(watch, c.watch) << c.args.front();
    EXPECT_EQ(json, c.json) << c.args.front();
    EXPECT_NE(cli.help().find("  --watch [S]  every S seconds\n"), std::string::npos) << cli.help();
  }
}

TEST(Options, BadAliasesAreProgrammingErrors) {
  std::string s;
  bool b = false;
  Parser cli("p");
  EXPECT_THROW(cli.alias("-a"), std::logic_error);  // no row yet
  cli.value("--name", "N", "", s).alias("-n");
  EXPECT_THROW(cli.flag("--other", "", b).alias("-n"), std::logic_error);
  EXPECT_THROW(cli.flag("--third", "", b).alias("-h"), std::logic_error);
  EXPECT_THROW(cli.flag("--fourth", "", b).alias("--f"), std::logic_error);
  cli.positional("P", "", s);
  EXPECT_THROW(cli.alias("-p"), std::logic_error);
}

TEST(Options, IntegersAreWhole) {
  EXPECT_EQ(parse_integer("42", 0, 100), 42);
  EXPECT_THROW((void)parse_integer("4.2", 0, 100), std::invalid_argument);
  EXPECT_THROW((void)parse_integer("101", 0, 100), std::invalid_argument);
}

}  // namespace
}  // namespace hydro::options
