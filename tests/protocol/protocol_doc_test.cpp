// PROTOCOL.md is the spec people read; commands.def is what the code runs.
// These tests fail when one lists something the other does not.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "hydro/protocol/codec.h"

namespace hp = hydro::protocol;
namespace {

using Row = std::vector<std::string>;

std::string read_doc() {
  std::ifstream in(HYDRO_PROTOCOL_MD);
  EXPECT_TRUE(in) << "cannot open " << HYDRO_PROTOCOL_MD;
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::string trim(const std::string& s) {
  const auto begin = s.find_first_not_of(" \t");
  if (begin == std::string::npos) return "";
  return s.substr(begin, s.find_last_not_of(" \t") - begin + 1);
}

// Cell text without surrounding spaces and backticks; "—" means empty.
std::string cell(const std::string& raw) {
  std::string text = trim(raw);
  if (text.size() >= 2 && text.front() == '`' && text.back() == '`') {
    text = text.substr(1, text.size() - 2);
  }
  return text == "—" ? "" : text;
}

// The body rows of the first table after the line `heading`.
std::vector<Row> table_after(const std::string& doc, const std::string& heading) {
  std::istringstream lines(doc);
  std::string line;
  bool in_section = false;
  bool in_table = false;
  std::vector<Row> rows;
  size_t row_index = 0;
  while (std::getline(lines, line)) {
    if (!in_section) {
      in_section = line == heading;
      continue;
    }
    if (line.rfind("|", 0) != 0) {
      if (in_table) break;
      if (line.rfind("#", 0) == 0) break;  // next section without a table
      continue;
    }
    in_table = true;
    if (row_index++ < 2) continue;  // header and |---| separator
    Row row;
    std::string::size_type start = 1;
    std::string::size_type bar;
    while ((bar = line.find('|', start)) != std::string::npos) {
      row.push_back(cell(line.substr(start, bar - start)));
      start = bar + 1;
    }
    rows.push_back(row);
  }
  EXPECT_FALSE(rows.empty()) << "no table after \"" << heading << "\" in PROTOCOL.md";
  return rows;
}

// The first column of a table, in order.
std::vector<std::string> first_column(const std::vector<Row>& rows) {
  std::vector<std::string> out;
  for (const Row& row : rows) out.push_back(row.at(0));
  return out;
}

TEST(ProtocolDoc, CommandsMatchTable) {
  struct Entry {
    std::string id, name, args;
  };
  const std::vector<Entry> expected = {
#define HYDRO_COMMAND(id, ident, text, min, max, doc) {#id, text, doc},
#include "hydro/protocol/commands.def"
  };
  const auto rows = table_after(read_doc(), "## Commands");
  ASSERT_EQ(rows.size(), expected.size()) << "PROTOCOL.md lists another number of commands";
  for (size_t i = 0; i < rows.size(); ++i) {
    ASSERT_GE(rows[i].size(), 3U);
    EXPECT_EQ(rows[i][0], expected[i].id) << "row " << i;
    EXPECT_EQ(rows[i][1], expected[i].name) << "row " << i;
    EXPECT_EQ(rows[i][2], expected[i].args) << "arguments of " << expected[i].name;
  }
}

TEST(ProtocolDoc, ChannelsMatchTable) {
  struct Entry {
    std::string index, name;
    unsigned long max_ms;
    bool dosing;
  };
  const std::vector<Entry> expected = {
#define HYDRO_CHANNEL(index, name, max_ms, dosing) {#index, #name, max_ms, dosing != 0},
#include "hydro/protocol/commands.def"
  };
  const auto rows = table_after(read_doc(), "## Channels");
  ASSERT_EQ(rows.size(), expected.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    ASSERT_GE(rows[i].size(), 4U);
    EXPECT_EQ(rows[i][0], expected[i].index);
    EXPECT_EQ(rows[i][1], expected[i].name);
    EXPECT_EQ(rows[i][2], std::to_string(expected[i].max_ms)) << expected[i].name;
    EXPECT_EQ(rows[i][3], expected[i].dosing ? "dosing" : "") << expected[i].name;
  }
}

TEST(ProtocolDoc, NakErrAndResetNamesMatchTable) {
  const std::vector<std::string> naks = {
#define HYDRO_NAK(ident, text) text,
#include "hydro/protocol/commands.def"
  };
  const std::vector<std::string> errs = {
#define HYDRO_ERR(name) #name,
#include "hydro/protocol/commands.def"
  };
  const std::vector<std::string> causes = {
#define HYDRO_RESET_CAUSE(ident, text) text,
#include "hydro/protocol/commands.def"
  };
  const std::string doc = read_doc();
  EXPECT_EQ(first_column(table_after(doc, "### NAK reasons")), naks);
  EXPECT_EQ(first_column(table_after(doc, "### ERR codes")), errs);
  EXPECT_EQ(first_column(table_after(doc, "### Reset causes")), causes);
}

TEST(ProtocolDoc, LimitsMatchTable) {
  std::map<std::string, std::string> expected = {
#define HYDRO_LIMIT(name, value) {#name, std::to_string(hp::limits::name)},
#include "hydro/protocol/commands.def"
  };
  std::map<std::string, std::string> documented;
  for (const Row& row : table_after(read_doc(), "## Limits")) documented[row.at(0)] = row.at(1);
  EXPECT_EQ(documented, expected);
}

// Example frames in the document carry real CRCs (XXXX marks a placeholder).
TEST(ProtocolDoc, ExampleFramesAreValid) {
  std::istringstream lines(read_doc());
  std::string line;
  int checked = 0;
  while (std::getline(lines, line)) {
    if (line.rfind("    ", 0) != 0 || line.find('*') == std::string::npos ||
        line.find("XXXX") != std::string::npos || line.find('<') != std::string::npos) {
      continue;
    }
    const std::string frame_text = line.substr(4);
    hp::Frame frame;
    EXPECT_EQ(hp::parse_frame(frame_text.data(), frame_text.size(), frame), hp::ParseStatus::ok)
        << frame_text;
    ++checked;
  }
  EXPECT_GE(checked, 3);
}

}  // namespace
