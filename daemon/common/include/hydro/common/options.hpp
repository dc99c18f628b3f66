#pragma once
// The one command-line parser of hydroctl's programs (hydrod, mega-sim,
// control-bench, hydroctl): options are rows, and the same rows parse the
// arguments and write the --help text, so the two cannot disagree.
//
//   std::string config;
//   bool verbose = false;
//   double speed = 1.0;
//   hydro::options::Parser cli("hydrod --config FILE [options]",
//                              "The hydroctl controller daemon.");
//   cli.value("--config", "FILE", "the JSON config", config).required();
//   cli.number("--speed", "X", "X times real time (default 1)", speed, 0, 1e6);
//   cli.flag("--verbose", "say more", verbose);
//   cli.flag("--version", "print the version and exit", show_version);
//   cli.positional("PATH", "where to write", path);
//   try {
//     if (!cli.parse(args)) { std::cout << cli.help(); return 0; }  // --help / -h
//   } catch (const hydro::options::UsageError& e) {
//     std::cerr << "hydrod: " << e.what() << "\n"; return 2;      // names the option
//   }
//
// Accepted forms: `--name value`, `--name=value`, `--flag`, a short alias
// (`-i value`), positionals in row order, and `--` (everything after it is
// positional). `--help` and `-h`
// are built in. A row's setter may throw std::invalid_argument with what was
// wrong ("expected a number, got 'x'"); the parser prefixes the option's
// name ("--speed: expected a number, got 'x'"). Rows are checked in the
// order they were added; required ones that are missing are reported after
// every argument was read.
#include <cstddef>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace hydro::options {

// Bad command line; what() names the option or argument at fault.
class UsageError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// Reads a decimal number (what std::from_chars accepts, finite) within
// [lo, hi]; throws std::invalid_argument saying what is wrong, without an
// option name (the parser adds it).
double parse_number(std::string_view text, double lo, double hi);
// The same for a whole number.
long long parse_integer(std::string_view text, long long lo, long long hi);

// One row of a two-column help text: `left` (with its indent), then `text`
// from `column` on, its continuation lines ('\n') indented to the column. A
// left side too wide for the column puts the text on the next line.
std::string help_row(const std::string& left, const std::string& text, std::size_t column);

class Parser {
 public:
  using Setter = std::function<void(const std::string& value)>;

  // `usage`: the synopsis after "usage: "; `description`: what the program
  // does, shown under it (may be several lines).
  Parser(std::string usage, std::string description = {});

  // --name without a value: calls `on`, or sets `target` to true.
  Parser& flag(std::string name, std::string help, std::function<void()> on);
  Parser& flag(std::string name, std::string help, bool& target);
  // --name VALUE (METAVAR in the help). Given twice, the setter runs twice:
  // assignment keeps the last, a push_back collects every one.
  Parser& value(std::string name, std::string metavar, std::string help, Setter on);
  Parser& value(std::string name, std::string metavar, std::string help, std::string& target);
  Parser& value(std::string name, std::string metavar, std::string help,
                std::optional<std::string>& target);
  // --name X, a number within [lo, hi] (the range is checked, not shown:
  // say it in `help` if people need it).
  Parser& number(std::string name, std::string metavar, std::string help, double& target,
                 double lo, double hi);
  // --name [VALUE]: the setter gets "" when no value follows. The next
  // argument is its value unless it looks like an option ("-x"); `--name=`
  // gives the value explicitly.
  Parser& optional_value(std::string name, std::string metavar, std::string help, Setter on);
  // A positional argument, filled in row order.
  Parser& positional(std::string metavar, std::string help, Setter on);
  Parser& positional(std::string metavar, std::string help, std::string& target);
  // Every positional argument left after the single ones (at most one such row).
  Parser& rest(std::string metavar, std::string help, Setter on);

  // --version / -V: sets `wanted` (the program prints version::text()).
  Parser& version(bool& wanted);

  // The last row added must be given (a positional: must be present).
  Parser& required();
  // A one-letter alias ("-i") for the last option row added.
  Parser& alias(std::string short_name);
  // Options are read only before the first positional; from there on every
  // argument is positional (a command's own options go to its parser, as
  // in `hydroctl --socket S status --json`).
  Parser& options_first();
  // Text after the option list in --help (signals, exit codes, ...).
  Parser& epilog(std::string text);

  // false when --help or -h was given (the caller prints help() and exits 0);
  // true when every argument was taken. Throws UsageError otherwise. Parsing
  // stops at --help, so a later bad argument does not hide the help.
  [[nodiscard]] bool parse(const std::vector<std::string>& args) const;
  // The options, each with whether a value follows it (shell completion).
  struct Option {
    std::string name;
    bool takes_value;
  };
  [[nodiscard]] std::vector<Option> options() const;

  // "usage: ...", the description, one line per row (help text aligned, its
  // own '\n's indented to the column), then the epilog.
  [[nodiscard]] std::string help() const;

 private:
  enum class Kind { flag, value, optional_value, positional, rest };
  struct Row {
    Kind kind;
    std::string name;  // "--elf"; the metavar for positionals
    std::string metavar;
    std::string help;
    Setter set;
    bool required = false;
    std::string alias{};  // "-i", or empty
  };
  [[nodiscard]] static bool is_option(const Row& r) {
    return r.kind == Kind::flag || r.kind == Kind::value || r.kind == Kind::optional_value;
  }
  Parser& add(Row row);
  [[nodiscard]] const Row* find(std::string_view name) const;
  static void apply(const Row& row, const std::string& value);

  std::string usage_;
  std::string description_;
  std::string epilog_;
  bool options_first_ = false;
  std::vector<Row> rows_;
};

}  // namespace hydro::options
