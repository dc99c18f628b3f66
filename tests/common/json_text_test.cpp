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

}  // namespace
