#pragma once
// `hydroctl fis ...`: evaluate, check and plot a FIS config without a daemon.
#include <iosfwd>
#include <string>
#include <vector>

#include "hydro/common/options.hpp"

namespace hydro::fis {

// args exclude "fis" (e.g. {"eval", "--config", "x.json", "--ph", "4.5", "--tds", "300"}).
// Returns the process exit code: 0 ok, 1 failure (bad config or input), 2 usage error.
int cli_main(const std::vector<std::string>& args, std::istream& in, std::ostream& out,
             std::ostream& err);
// For shell completion: the subcommands, and one subcommand's options (none
// for an unknown name).
std::vector<std::string> subcommands();
std::vector<options::Parser::Option> subcommand_options(const std::string& name);

}  // namespace hydro::fis
