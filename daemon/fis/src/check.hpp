#pragma once
// Fis::build's checks: the variables and terms of a definition, its rules
// compiled from text, and terms no rule mentions. Every problem goes into
// `issues` with its JSON path under `path`.
#include <string>
#include <vector>

#include "engine.hpp"
#include "hydro/fis/fis.hpp"

namespace hydro::fis::detail {

// Inputs and outputs: names, universes, terms and their points, and names
// unique across both sides.
void check_variables(const Definition& def, const std::string& path, config::Issues& issues);
// The rules parsed against sound variables; an error per rule that is not.
std::vector<Rule> compile_rules(const Definition& def, const std::string& path,
                                config::Issues& issues);
// A warning per term no rule mentions: harmless, but usually a typo elsewhere.
void warn_unused_terms(const Definition& def, const std::vector<Rule>& rules,
                       const std::string& path, config::Issues& issues);

}  // namespace hydro::fis::detail
