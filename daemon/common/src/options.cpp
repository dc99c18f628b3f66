#include "hydro/common/options.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <sstream>
#include <utility>

namespace hydro::options {
namespace {

// Help column: options longer than this put their text on the next line.
constexpr std::size_t kMaxColumn = 28;

std::string shown(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

// "-x", "--name", "--name=v": not "-" alone or a negative number ("-5ml"),
// which are positionals.
bool looks_like_option(const std::string& arg) {
  return arg.size() > 1 && arg[0] == '-' && std::isdigit(static_cast<unsigned char>(arg[1])) == 0 &&
         arg[1] != '.';
}

}  // namespace

std::string help_row(const std::string& left, const std::string& text, std::size_t column) {
  std::string out = left;
  if (out.size() + 2 > column)
    out += "\n" + std::string(column, ' ');
  else
    out.resize(column, ' ');
  std::string body = text;
  for (std::size_t nl = body.find('\n'); nl != std::string::npos; nl = body.find('\n', nl + 1))
    body.insert(nl + 1, column, ' ');
  return out + body + "\n";
}

double parse_number(std::string_view text, double lo, double hi) {
  double value = 0.0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (text.empty() || ec != std::errc{} || ptr != end || !std::isfinite(value))
    throw std::invalid_argument("expected a number, got '" + std::string(text) + "'");
  if (value < lo || value > hi)
    throw std::invalid_argument("must be within " + shown(lo) + ".." + shown(hi) + ", got " +
                                std::string(text));
  return value;
}

long long parse_integer(std::string_view text, long long lo, long long hi) {
  long long value = 0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (text.empty() || ec != std::errc{} || ptr != end)
    throw std::invalid_argument("expected a whole number, got '" + std::string(text) + "'");
  if (value < lo || value > hi)
    throw std::invalid_argument("must be within " + std::to_string(lo) + ".." + std::to_string(hi) +
                                ", got " + std::string(text));
  return value;
}

Parser::Parser(std::string usage, std::string description)
    : usage_(std::move(usage)), description_(std::move(description)) {}

Parser& Parser::add(Row row) {
  if (is_option(row)) {
    if (row.name.rfind("--", 0) != 0 || row.name.size() < 3 || find(row.name) != nullptr ||
        row.name == "--help")
      throw std::logic_error("option row '" + row.name + "': needs a new --name");
  }
  if (row.kind == Kind::rest &&
      std::any_of(rows_.begin(), rows_.end(), [](const Row& r) { return r.kind == Kind::rest; }))
    throw std::logic_error("option rows: only one rest() row");
  rows_.push_back(std::move(row));
  return *this;
}

Parser& Parser::flag(std::string name, std::string help, std::function<void()> on) {
  return add(
      {Kind::flag, std::move(name), {}, std::move(help), [on = std::move(on)](const std::string&) {
         on();
       }});
}

Parser& Parser::flag(std::string name, std::string help, bool& target) {
  return flag(std::move(name), std::move(help), [&target] { target = true; });
}

Parser& Parser::version(bool& wanted) {
  return flag("--version", "print the version and exit", wanted).alias("-V");
}

Parser& Parser::value(std::string name, std::string metavar, std::string help, Setter on) {
  return add({Kind::value, std::move(name), std::move(metavar), std::move(help), std::move(on)});
}

Parser& Parser::value(std::string name, std::string metavar, std::string help,
                      std::string& target) {
  return value(std::move(name), std::move(metavar), std::move(help),
               [&target](const std::string& v) { target = v; });
}

Parser& Parser::value(std::string name, std::string metavar, std::string help,
                      std::optional<std::string>& target) {
  return value(std::move(name), std::move(metavar), std::move(help),
               [&target](const std::string& v) { target = v; });
}

Parser& Parser::number(std::string name, std::string metavar, std::string help, double& target,
                       double lo, double hi) {
  return value(std::move(name), std::move(metavar), std::move(help),
               [&target, lo, hi](const std::string& v) { target = parse_number(v, lo, hi); });
}

Parser& Parser::optional_value(std::string name, std::string metavar, std::string help, Setter on) {
  return add(
      {Kind::optional_value, std::move(name), std::move(metavar), std::move(help), std::move(on)});
}

Parser& Parser::positional(std::string metavar, std::string help, Setter on) {
  std::string name = metavar;
  return add(
      {Kind::positional, std::move(name), std::move(metavar), std::move(help), std::move(on)});
}

Parser& Parser::positional(std::string metavar, std::string help, std::string& target) {
  return positional(std::move(metavar), std::move(help),
                    [&target](const std::string& v) { target = v; });
}

Parser& Parser::rest(std::string metavar, std::string help, Setter on) {
  std::string name = metavar;
  return add({Kind::rest, std::move(name), std::move(metavar), std::move(help), std::move(on)});
}

Parser& Parser::required() {
  if (rows_.empty() || rows_.back().kind == Kind::flag)
    throw std::logic_error("required(): follows a value or positional row");
  rows_.back().required = true;
  return *this;
}

Parser& Parser::alias(std::string short_name) {
  if (rows_.empty() || !is_option(rows_.back()) || short_name.size() != 2 || short_name[0] != '-' ||
      short_name[1] == '-' || short_name == "-h" || find(short_name) != nullptr)
    throw std::logic_error("alias '" + short_name + "': needs a new -x after an option row");
  rows_.back().alias = std::move(short_name);
  return *this;
}

Parser& Parser::options_first() {
  options_first_ = true;
  return *this;
}

Parser& Parser::epilog(std::string text) {
  epilog_ = std::move(text);
  return *this;
}

std::vector<Parser::Option> Parser::options() const {
  std::vector<Option> out{{"--help", false}};
  for (const Row& r : rows_) {
    if (!is_option(r)) continue;
    const bool takes_value = r.kind == Kind::value;
    out.push_back({r.name, takes_value});
    if (!r.alias.empty()) out.push_back({r.alias, takes_value});
  }
  return out;
}

const Parser::Row* Parser::find(std::string_view name) const {
  for (const Row& r : rows_)
    if (is_option(r) && (r.name == name || (!r.alias.empty() && r.alias == name))) return &r;
  return nullptr;
}

void Parser::apply(const Row& row, const std::string& value) {
  try {
    row.set(value);
  } catch (const UsageError&) {
    throw;
  } catch (const std::invalid_argument& e) {
    throw UsageError(row.name + ": " + e.what());
  }
}

bool Parser::parse(const std::vector<std::string>& args) const {
  std::vector<bool> given(rows_.size(), false);
  auto mark = [&](const Row& row) { given[static_cast<std::size_t>(&row - rows_.data())] = true; };
  std::size_t next_positional = 0;  // index into rows_ to search from
  bool only_positional = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (!only_positional && arg == "--") {
      only_positional = true;
      continue;
    }
    if (!only_positional && (arg == "--help" || arg == "-h")) return false;
    if (!only_positional && looks_like_option(arg)) {
      const auto eq = arg.find('=');
      const std::string name = arg.substr(0, eq);
      const Row* row = find(name);
      if (row == nullptr) throw UsageError("unknown option '" + name + "' (see --help)");
      if (row->kind == Kind::flag) {
        if (eq != std::string::npos) throw UsageError(name + ": takes no value");
        apply(*row, {});
      } else if (eq != std::string::npos) {
        apply(*row, arg.substr(eq + 1));
      } else if (row->kind == Kind::optional_value) {
        const bool follows = i + 1 < args.size() && !looks_like_option(args[i + 1]);
        apply(*row, follows ? args[++i] : std::string());
      } else if (i + 1 < args.size()) {
        apply(*row, args[++i]);
      } else {
        throw UsageError(name + ": missing value");
      }
      mark(*row);
      continue;
    }
    while (next_positional < rows_.size() && rows_[next_positional].kind != Kind::positional)
      ++next_positional;
    const Row* row = next_positional < rows_.size() ? &rows_[next_positional++] : nullptr;
    if (row == nullptr) {
      const auto rest = std::find_if(rows_.begin(), rows_.end(),
                                     [](const Row& r) { return r.kind == Kind::rest; });
      if (rest == rows_.end()) throw UsageError("unexpected argument '" + arg + "' (see --help)");
      row = &*rest;
    }
    apply(*row, arg);
    mark(*row);
    only_positional = only_positional || options_first_;
  }
  for (std::size_t r = 0; r < rows_.size(); ++r)
    if (rows_[r].required && !given[r]) throw UsageError(rows_[r].name + " is required");
  return true;
}

std::string Parser::help() const {
  auto left = [](const Row& r) {
    if (r.kind == Kind::positional || r.kind == Kind::rest) return r.metavar;
    const std::string name = r.alias.empty() ? r.name : r.alias + ", " + r.name;
    if (r.metavar.empty()) return name;
    return name + (r.kind == Kind::optional_value ? " [" + r.metavar + "]" : " " + r.metavar);
  };
  std::size_t column = std::string("--help").size();
  for (const Row& r : rows_) column = std::max(column, std::min(left(r).size(), kMaxColumn));
  column += 4;  // two spaces before, at least two after

  std::string out = "usage: " + usage_ + "\n";
  if (!description_.empty()) out += description_ + (description_.back() == '\n' ? "" : "\n");
  out += "\n";
  for (const Row& r : rows_) out += help_row("  " + left(r), r.help, column);
  out += help_row("  --help", "this text", column);
  if (!epilog_.empty()) out += "\n" + epilog_ + (epilog_.back() == '\n' ? "" : "\n");
  return out;
}

}  // namespace hydro::options
