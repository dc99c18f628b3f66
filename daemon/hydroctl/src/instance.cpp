#include "instance.hpp"

#include <algorithm>
#include <filesystem>
#include <ostream>
#include <system_error>

#include "hydro/common/config_reader.hpp"
#include "hydro/common/instance.hpp"

namespace hydro::cli {

namespace {

std::string instance_socket(const std::string& name, const Context& ctx, const char* from) {
  if (!instance::valid_name(name)) {
    throw UsageError(std::string(from) + ": instance name must be " + instance::kNameRule +
                     ", not '" + name + "'");
  }
  return instance::socket_path(name, ctx.runtime_dir);
}

ConfiguredDaemon read_daemon_config(const std::filesystem::path& file, std::string unit) {
  ConfiguredDaemon d{std::move(unit), file.string(), {}, {}};
  try {
    const auto root = config::load_json_file(d.file);
    config::Issues issues;
    const auto* serial = root.is_object() && root.contains("serial") ? &root["serial"] : nullptr;
    d.port = link::parse_link_config(config::ObjectReader(serial, "serial", issues), issues).port;
    if (!issues.ok()) d.problem = issues.errors().front().str();
  } catch (const std::exception& e) {
    d.problem = e.what();
  }
  return d;
}

}  // namespace

void use_instance(const std::string& name, const char* from, Context& ctx) {
  ctx.socket_path = instance_socket(name, ctx, from);
  ctx.instance = name;
  ctx.instance_on_command_line = true;
}

void use_instance_from_environment(Context& ctx) {
  if (!ctx.instance.empty())
    ctx.socket_path = instance_socket(ctx.instance, ctx, "HYDROCTL_INSTANCE");
}

std::vector<KnownDaemon> known_daemons(const Context& ctx) {
  namespace fs = std::filesystem;
  std::vector<KnownDaemon> out;
  const auto add = [&](std::string unit, std::string socket) {
    if (std::none_of(out.begin(), out.end(), [&](const auto& d) { return d.unit == unit; }))
      out.push_back({std::move(unit), std::move(socket)});
  };
  const std::string plain_socket = (fs::path(ctx.runtime_dir) / "hydrod.sock").string();
  std::error_code ec;
  if (fs::exists(fs::path(ctx.config_dir) / "hydroctl.json", ec) || fs::exists(plain_socket, ec))
    add("hydrod", plain_socket);
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(ctx.config_dir, ec))
    if (e.path().extension() == ".json" && e.path().stem() != "hydroctl") names.push_back(e.path().stem().string());
  for (const auto& e : fs::directory_iterator(ctx.runtime_dir, ec))
    if (e.is_directory(ec) && fs::exists(e.path() / "hydrod.sock", ec)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  for (const auto& n : names)
    if (instance::valid_name(n)) add("hydrod@" + n, instance::socket_path(n, ctx.runtime_dir));
  return out;
}

std::vector<ConfiguredDaemon> configured_daemons(const std::string& dir) {
  std::vector<ConfiguredDaemon> out;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const auto& path = entry.path();
    if (path.extension() != ".json") continue;
    const std::string stem = path.stem().string();
    if (stem == "hydroctl") {
      out.push_back(read_daemon_config(path, "hydrod"));
    } else if (instance::valid_name(stem)) {
      out.push_back(read_daemon_config(path, "hydrod@" + stem));
    }
  }
  // directory_iterator's order is the file system's.
  std::sort(out.begin(), out.end(), [](const auto& x, const auto& y) { return x.unit < y.unit; });
  return out;
}

std::vector<std::string> users_of(const link::PortInfo& p,
                                  const std::vector<ConfiguredDaemon>& daemons) {
  std::vector<std::string> units;
  for (const auto& d : daemons)
    if (d.problem.empty() && link::selects(d.port, p)) units.push_back(d.unit);
  return units;
}

void print_unmatched(const std::vector<link::PortInfo>& ports,
                     const std::vector<ConfiguredDaemon>& daemons, std::ostream& o) {
  for (const auto& d : daemons) {
    if (!d.problem.empty()) {
      o << d.unit << " (" << d.file << "): port unknown: " << d.problem << '\n';
    } else if (std::none_of(ports.begin(), ports.end(),
                            [&](const auto& p) { return link::selects(d.port, p); })) {
      o << d.unit << " (" << d.file << "): " << d.port.describe() << " is not present\n";
    }
  }
}

}  // namespace hydro::cli
