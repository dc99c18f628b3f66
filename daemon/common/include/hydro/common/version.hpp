#pragma once
// --version for every program (hydrod, hydroctl, mega-sim): the CMake
// project version plus the git revision when built from a checkout.
#include <string>

namespace hydro::version {

// "0.1.0" or "0.1.0 (git v0.1.0-3-gabc1234-dirty)".
std::string text();

// True when the first argument is --version or -V: each main checks this
// first, before its own argument parsing (and any environment it reads), and
// returns print(program). Its parser lists the option too (Parser::version),
// for --help and for a --version after other options.
bool requested(int argc, const char* const* argv);

// Writes "<program> <text()>" to stdout; returns the exit status (0, or 1
// when stdout cannot be written).
int print(const char* program);

}  // namespace hydro::version
