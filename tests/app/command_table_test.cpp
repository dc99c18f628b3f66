// docs/socket.md and docs/mqtt.md are kept in step with the one operator
// command table (hydro/common/operator_commands.hpp), as protocol_doc_test
// does for PROTOCOL.md: every command has its section, every field is
// named there, and the MQTT allow-list is exactly the remote rows.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>

#include "hydro/app/requests.hpp"
#include "hydro/common/operator_commands.hpp"

namespace hydro::app {
namespace {

std::string read_doc(const char* name) {
  std::ifstream in(std::string(HYDRO_SOURCE_DIR) + "/docs/" + name);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::set<std::string> backticked(const std::string& text) {
  std::set<std::string> out;
  static const std::regex word("`([a-z_]+)`");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), word); it != std::sregex_iterator(); ++it)
    out.insert((*it)[1]);
  return out;
}

// "### `pause`, `resume`" sections under "## Commands": each name -> body.
std::map<std::string, std::string> socket_sections() {
  const std::string doc = read_doc("socket.md");
  const auto start = doc.find("\n## Commands");
  const auto end = doc.find("\n## ", start + 1);
  std::map<std::string, std::string> out;
  std::istringstream lines(doc.substr(start, end - start));
  std::vector<std::string> current;
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("### ", 0) == 0) {
      const auto names = backticked(line);
      current.assign(names.begin(), names.end());
      for (const auto& n : current) out[n];
    } else {
      for (const auto& n : current) out[n] += line + "\n";
    }
  }
  return out;
}

TEST(CommandTable, SocketDocHasASectionForEveryCommandNamingEveryField) {
  const auto sections = socket_sections();
  std::set<std::string> table;
  for (const auto& c : ops::kCommands) {
    table.insert(std::string(c.name));
    const auto it = sections.find(std::string(c.name));
    ASSERT_NE(it, sections.end()) << "docs/socket.md has no ### section for " << c.name;
    for (const auto& f : c.fields) {
      const std::string name(f.name);
      EXPECT_TRUE(it->second.find("`" + name + "`") != std::string::npos ||
                  it->second.find("\"" + name + "\"") != std::string::npos)
          << "docs/socket.md, section " << c.name << ", does not name field " << name;
    }
  }
  for (const auto& [name, body] : sections)
    EXPECT_TRUE(table.count(name)) << "docs/socket.md documents " << name << ", not in the table";
}

TEST(CommandTable, MqttDocListsExactlyTheRemoteCommands) {
  const std::string doc = read_doc("mqtt.md");
  const auto start = doc.find("\n## Commands");
  const auto end = doc.find("\n## ", start + 1);
  std::istringstream lines(doc.substr(start, end - start));
  std::map<std::string, std::string> rows;
  std::string socket_only;
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("| `", 0) == 0) {
      const auto cells = line.find(" | ");
      for (const auto& n : backticked(line.substr(0, cells))) rows[n] = line.substr(cells);
    }
  }
  const auto so = doc.find("Socket-only commands");
  ASSERT_NE(so, std::string::npos);
  socket_only = doc.substr(so, doc.find(')', so) - so);
  for (const auto& c : ops::kCommands) {
    const std::string name(c.name);
    if (!c.remote) {
      EXPECT_FALSE(rows.count(name)) << "docs/mqtt.md lists socket-only " << name;
      EXPECT_TRUE(backticked(socket_only).count(name)) << "docs/mqtt.md: " << name << " not named socket-only";
      continue;
    }
    ASSERT_TRUE(rows.count(name)) << "docs/mqtt.md has no row for remote command " << name;
    for (const auto& f : c.fields)
      EXPECT_NE(rows[name].find("`" + std::string(f.name) + "`"), std::string::npos)
          << "docs/mqtt.md, row " << name << ", does not name field " << f.name;
  }
}

// Every row parses: a request with its required fields (the first choice,
// the smallest value) gives a command; without one it names the field.
TEST(CommandTable, EveryRowParsesAndNamesAMissingRequiredField) {
  for (const auto& c : ops::kCommands) {
    nlohmann::json req = {{"cmd", c.name}};
    for (const auto& f : c.fields) {
      if (!f.required) continue;
      switch (f.type) {
        case ops::Type::pump:
        case ops::Type::dosing_pump: req[std::string(f.name)] = "ph_up"; break;
        case ops::Type::choice: req[std::string(f.name)] = std::string(f.choices[1]); break;
        default: req[std::string(f.name)] = f.min; break;
      }
    }
    if (c.name == "dose") req["ms"] = 100;
    if (c.name == "set_band") req["ph_min"] = 5.0;  // at least one bound
    if (c.name == "profile") req["name"] = "kale";  // action show needs one
    if (c.name == "bottle") req["pump"] = "ph_up", req["ml"] = 500;  // action set needs both
    EXPECT_TRUE(parse_request(req, 0).command) << req.dump() << ": " << parse_request(req, 0).error_message;
    for (const auto& f : c.fields) {
      if (!f.required) continue;
      auto without = req;
      without.erase(std::string(f.name));
      const auto parsed = parse_request(without, 0);
      EXPECT_FALSE(parsed.command) << without.dump();
      EXPECT_NE(parsed.error_message.find(std::string(f.name) + ": is required"), std::string::npos)
          << parsed.error_message;
    }
  }
}

}  // namespace
}  // namespace hydro::app
