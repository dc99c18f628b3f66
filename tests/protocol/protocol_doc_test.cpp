// PROTOCOL.md is the spec people read; commands.def is what the code runs.
// These tests fail when one lists something the other does not.
#include <gtest/gtest.h>

#include <algorithm>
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

// The lines of the section under `heading`, up to the next heading.
std::vector<std::string> section_lines(const std::string& doc, const std::string& heading) {
  std::istringstream lines(doc);
  std::string line;
  std::vector<std::string> out;
  bool in_section = false;
  while (std::getline(lines, line)) {
    if (!in_section) {
      in_section = line == heading;
    } else if (line.rfind("#", 0) == 0) {
      break;
    } else {
      out.push_back(line);
    }
  }
  EXPECT_FALSE(out.empty()) << "no section \"" << heading << "\" in PROTOCOL.md";
  return out;
}

// Every `code span` in a text, in order.
std::vector<std::string> backticked(const std::string& text) {
  std::vector<std::string> out;
  for (auto open = text.find('`'); open != std::string::npos; open = text.find('`', open)) {
    const auto close = text.find('`', open + 1);
    if (close == std::string::npos) break;
    out.push_back(text.substr(open + 1, close - open - 1));
    open = close + 1;
  }
  return out;
}

template <class T>
bool contains(const std::vector<T>& all, const T& one) {
  return std::find(all.begin(), all.end(), one) != all.end();
}

const std::vector<std::string> kFieldKeys = {
#define HYDRO_FIELD(ident, text) text,
#include "hydro/protocol/commands.def"
};

TEST(ProtocolDoc, FieldsMatchTable) {
  EXPECT_EQ(first_column(table_after(read_doc(), "### Fields")), kFieldKeys);
}

// What the Commands table says a reply carries are keys of the table: a
// field, a channel's remaining time (STATUS) or its cap (HELLO), or one of
// the relay levels the `relays` field takes.
TEST(ProtocolDoc, ReplyFieldsOfCommandsAreTableKeys) {
  std::vector<std::string> known = kFieldKeys;
  for (uint8_t i = 0; i < hp::kChannelCount; ++i) {
    known.push_back(hp::name(static_cast<hp::Channel>(i)));
    known.push_back(hp::max_field(static_cast<hp::Channel>(i)));
  }
#define HYDRO_RELAYS(name) known.push_back(#name);
#include "hydro/protocol/commands.def"
  int checked = 0;
  for (const std::string& line : section_lines(read_doc(), "## Commands")) {
    if (line.rfind("| ", 0) != 0) continue;
    std::vector<std::string> cells;
    for (auto start = line.find('|') + 1, bar = line.find('|', start); bar != std::string::npos;
         start = bar + 1, bar = line.find('|', start))
      cells.push_back(line.substr(start, bar - start));
    if (cells.size() < 4 || trim(cells[0]) == "id") continue;
    for (const std::string& key : backticked(cells[3])) {
      EXPECT_TRUE(contains(known, key)) << "`" << key << "` in the reply of" << cells[1];
      ++checked;
    }
  }
  EXPECT_GE(checked, 20);
}

TEST(ProtocolDoc, RepliesMatchTable) {
  const std::vector<std::string> expected = {
#define HYDRO_REPLY(ident, text) text,
#include "hydro/protocol/commands.def"
  };
  std::vector<std::string> documented;  // "- `<seq> OK <CMD> ...` — ..."
  for (const std::string& line : section_lines(read_doc(), "## Replies")) {
    if (line.rfind("- `<seq> ", 0) != 0) continue;
    const auto word = line.find(' ', 3) + 1;
    documented.push_back(line.substr(word, line.find(' ', word) - word));
  }
  EXPECT_EQ(documented, expected);
}

// The example line of every event, in table order, with only table keys;
// the values of `end` and `reason` are those of the table.
TEST(ProtocolDoc, EventsMatchTable) {
  const std::vector<std::string> expected = {
#define HYDRO_EVENT(ident, text) text,
#include "hydro/protocol/commands.def"
  };
  const auto lines = section_lines(read_doc(), "## Events (unsolicited)");
  std::vector<std::string> documented;
  std::string prose;
  for (const std::string& line : lines) {
    if (line.rfind("    ! ", 0) != 0) {
      prose += line + "\n";
      continue;
    }
    std::istringstream tokens(line.substr(6, line.find('*') - 6));
    std::string token;
    tokens >> token;
    documented.push_back(token);
    while (tokens >> token)
      EXPECT_TRUE(contains(kFieldKeys, token.substr(0, token.find('=')))) << token << " in " << line;
  }
  EXPECT_EQ(documented, expected);
  const auto words = backticked(prose);
#define HYDRO_PULSE_END(name) EXPECT_TRUE(contains(words, std::string(#name))) << #name;
#include "hydro/protocol/commands.def"
#define HYDRO_FAILSAFE_REASON(name) EXPECT_TRUE(contains(words, std::string(#name))) << #name;
#include "hydro/protocol/commands.def"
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
