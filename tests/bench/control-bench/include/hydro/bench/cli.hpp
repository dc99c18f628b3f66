#pragma once
// control-bench's command line, separate from main so tests can run it.
#include <ostream>
#include <string>
#include <vector>

namespace hydro::bench {

// Returns the exit status: 0, 2 for a bad option, 1 for anything else.
int run_cli(const std::vector<std::string>& argv, const std::string& default_root, std::ostream& out,
            std::ostream& err);

}  // namespace hydro::bench
