#include "config_check.hpp"

#include <filesystem>
#include <system_error>

#include "hydro/common/instance.hpp"
#include "hydro/config/instance.hpp"

namespace hydro::cli {

namespace {

namespace fs = std::filesystem;

// Symlinks and relative paths resolved, so `cd /etc/hydroctl; hydroctl config
// check east.json` is hydrod@east's file too.
fs::path resolved(const fs::path& p) {
  std::error_code ec;
  auto r = fs::weakly_canonical(p, ec);
  return ec ? p.lexically_normal() : r;
}

}  // namespace

std::optional<std::string> config_check_instance(const std::string& file, const Context& ctx) {
  if (ctx.instance_on_command_line) return ctx.instance;
  const fs::path path = resolved(file);
  const std::string stem = path.stem().string();
  if (path.extension() == ".json" && path.parent_path() == resolved(ctx.config_dir)) {
    if (stem == "hydroctl") return std::nullopt;  // hydrod.service's own
    if (instance::valid_name(stem)) return stem;
  }
  if (!ctx.instance.empty()) return ctx.instance;
  return std::nullopt;
}

int check_config_file(const std::string& file, bool as_json, Context& ctx) {
  const auto name = config_check_instance(file, ctx);
  config::Issues issues;
  const auto cfg = name ? app::parse_instance_config_file(file, *name, issues)
                        : app::parse_config_file(file, issues);
  if (as_json) {
    const auto list = [](const std::vector<config::Issue>& v) {
      auto out = nlohmann::json::array();
      for (const auto& i : v) out.push_back({{"path", i.path}, {"message", i.message}});
      return out;
    };
    nlohmann::json j = {{"file", file},
                        {"ok", cfg.has_value()},
                        {"instance", name ? nlohmann::json(*name) : nlohmann::json()},
                        {"errors", list(issues.errors())},
                        {"warnings", list(issues.warnings())}};
    if (cfg && name)
      j["as_instance"] = {{"mqtt_device_id", cfg->telemetry.mqtt.device_id},
                          {"state_dir", instance::state_dir(*name)},
                          {"socket", instance::socket_path(*name)}};
    print_json(j, true, ctx);
    return cfg ? kOk : kFailed;
  }
  for (const auto& w : issues.warnings()) ctx.err << file << ": warning: " << w.str() << '\n';
  if (!cfg) {
    for (const auto& e : issues.errors()) ctx.err << file << ": " << e.str() << '\n';
    ctx.err << file << ": " << issues.errors().size() << " error"
            << (issues.errors().size() == 1 ? "" : "s") << "; hydrod"
            << (name ? "@" + *name : "") << " would refuse this file\n";
    return kFailed;
  }
  ctx.out << file << ": ok\n";
  // hydrod --instance NAME: the command line's state and socket beat the file's.
  if (name) {
    ctx.out << "as hydrod@" << *name << ": mqtt.device_id " << cfg->telemetry.mqtt.device_id
            << ", state " << instance::state_dir(*name) << ", socket "
            << instance::socket_path(*name) << '\n';
  }
  return kOk;
}

}  // namespace hydro::cli
