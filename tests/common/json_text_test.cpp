#include "hydro/common/json_text.hpp"

#include <gtest/gtest.h>

#include <string>

namespace {

using hydro::json_text::Options;
using hydro::json_text::parse;

std::string nest(std::size_t depth) { return std::string(depth, '[') + std::string(depth, ']'); }

struct Bad {
  const char* name;
  std::string text;
  std::string error;  // Error::str()
  Options options = {};
};

TEST(JsonText, EveryBadInputIsAnErrorWithLineAndColumn) {
  const Bad cases[] = {
      {"overflow", R"({"id":1e999})", "line 1, column 11: number overflow parsing '1e999'"},
      {"negative overflow", "{\n  \"x\": -1e400\n}", "line 2, column 13: number overflow parsing '-1e400'"},
      {"syntax", "{\"a\" 1}",
       "line 1, column 6: syntax error while parsing object separator - unexpected number literal; "
       "expected ':'"},
      {"trailing", "{} x",
       "line 1, column 4: syntax error while parsing value - invalid literal; last read: '{} x'; "
       "expected end of input"},
      {"empty", "", "line 1, column 1: syntax error while parsing value - unexpected end of input; "
                    "expected '[', '{', or a literal"},
      {"too deep", nest(65), "line 1, column 65: nested deeper than 64 levels"},
      {"far too deep", nest(200000), "line 1, column 65: nested deeper than 64 levels"},
      {"objects too deep", R"({"a":{"b":{"c":{"d":{}}}}})", "line 1, column 21: nested deeper than 4 levels",
       {.max_depth = 4}},
      {"comment not allowed", "{ // c\n}", "line 1, column 3: syntax error while parsing object key - "
                                           "invalid literal; last read: '{ /'; expected string literal"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const auto r = parse(c.text, c.options);
    ASSERT_FALSE(r.ok());
    EXPECT_TRUE(r.value.is_null());
    EXPECT_EQ(r.error->str(), c.error);
  }
}

TEST(JsonText, GoodInputParses) {
  EXPECT_EQ(parse(nest(64)).value.dump(), nest(64));
  EXPECT_EQ(parse(R"({"a":[1,2.5,"x",null,true]})").value["a"][1], 2.5);
  EXPECT_EQ(parse("18446744073709551615").value.get<std::uint64_t>(), 18446744073709551615u);
  EXPECT_EQ(parse("1e308").value.get<double>(), 1e308);
  const auto commented = parse("{ // a\n \"a\": 1 /* b */ }", {.comments = true});
  ASSERT_TRUE(commented.ok()) << commented.error->str();
  EXPECT_EQ(commented.value["a"], 1);
}

// Issue 20, item 1: outside bytes echoed into an error or cut in a name must
// never make the reply, the state or a log line throw or break.
TEST(JsonText, AParseErrorEchoesOnlyPrintableValidText) {
  for (const std::string& bad :
       {std::string("\xff"), std::string("{\"a\":\"\xc3\"}"), std::string("{\"a\":\"x\ny\"}"),
        std::string("\0{", 2), std::string("\xed\xa0\x80"), std::string("\xc0\xaf")}) {
    const auto r = parse(bad);
    ASSERT_FALSE(r.ok());
    const std::string m = r.error->str();
    EXPECT_NO_THROW((void)nlohmann::json(m).dump()) << m;  // valid UTF-8
    EXPECT_EQ(m.find_first_of(std::string("\n\0", 2)), std::string::npos) << m;
  }
  // nlohmann stops at a NUL as at the end: what follows must not be dropped unread.
  EXPECT_EQ(parse(std::string("{}\0{\"cmd\":\"x\"}", 14)).error->str(),
            "line 1, column 3: NUL byte in JSON text");
  EXPECT_EQ(parse(std::string("\0", 1)).error->str(), "line 1, column 1: NUL byte in JSON text");
  EXPECT_EQ(parse("\xff").error->str(),
            "line 1, column 1: syntax error while parsing value - invalid literal; last read: "
            "'\\xff'");
}

TEST(JsonText, DumpReplacesInvalidUtf8InsteadOfThrowing) {
  const nlohmann::json j = {{"error", std::string("abc\xff")}, {"cut", std::string("\xe2\x82")}};
  EXPECT_THROW((void)j.dump(), nlohmann::json::type_error);  // what hydrod did
  EXPECT_EQ(hydro::json_text::dump(j), "{\"cut\":\"\xef\xbf\xbd\",\"error\":\"abc\xef\xbf\xbd\"}");
  EXPECT_EQ(hydro::json_text::dump(nlohmann::json{{"a", 1}}, 1), "{\n \"a\": 1\n}");
}

TEST(JsonText, Utf8PrefixNeverCutsACharacter) {
  using hydro::json_text::utf8_prefix;
  const std::string name = std::string(31, 'a') + "\xe2\x82\xac";  // 31 x a, then the euro sign
  EXPECT_EQ(utf8_prefix(name, 32), std::string(31, 'a'));
  EXPECT_EQ(utf8_prefix(name, 34), name);
  EXPECT_EQ(utf8_prefix(name, 100), name);
  EXPECT_EQ(utf8_prefix("\xf0\x9f\x8c\xb1x", 3), "");
  EXPECT_EQ(utf8_prefix("\xf0\x9f\x8c\xb1x", 4), "\xf0\x9f\x8c\xb1");
  EXPECT_EQ(utf8_prefix("ab\xff"
                        "cd",
                        3),
            "ab\xff");  // an invalid byte is one unit
}

TEST(JsonText, PrintableKeepsCharactersAndEscapesTheRest) {
  using hydro::json_text::printable;
  const struct {
    std::string in;
    std::size_t max;
    std::string out;
  } cases[] = {
      {"plain text", 200, "plain text"},
      {"gr\xc3\xbcn \xe2\x82\xac \xf0\x9f\x8c\xb1", 200,
       "gr\xc3\xbcn \xe2\x82\xac \xf0\x9f\x8c\xb1"},
      {"a\nERROR forged\r\x1b[31m\x7f", 200, "a\\x0aERROR forged\\x0d\\x1b[31m\\x7f"},
      {std::string("nul\0byte", 8), 200, "nul\\x00byte"},
      {"abc\xff", 200, "abc\\xff"},
      {"\xfe\xff", 200, "\\xfe\\xff"},
      {"lone \x80 continuation", 200, "lone \\x80 continuation"},
      {"truncated \xe2\x82", 200, "truncated \\xe2\\x82"},
      {"overlong \xc0\xaf \xe0\x80\xaf", 200, "overlong \\xc0\\xaf \\xe0\\x80\\xaf"},
      {"surrogate \xed\xa0\x80", 200, "surrogate \\xed\\xa0\\x80"},
      {"beyond \xf4\x90\x80\x80", 200, "beyond \\xf4\\x90\\x80\\x80"},
      {"c1 \xc2\x85 next", 200, "c1 \\xc2\\x85 next"},
      {std::string(31, 'a') + "\xe2\x82\xac", 32, std::string(31, 'a') + "..."},
      {std::string(40, 'x'), 32, std::string(32, 'x') + "..."},
      {std::string(32, 'x'), 32, std::string(32, 'x')},
  };
  for (const auto& c : cases) {
    EXPECT_EQ(printable(c.in, c.max), c.out) << c.in;
    EXPECT_NO_THROW((void)nlohmann::json(printable(c.in, c.max)).dump()) << c.in;
  }
}

}  // namespace
