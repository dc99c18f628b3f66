// ISO-8601 times of every JSON the daemon writes (hydro/common/time_text.hpp).
#include "hydro/common/time_text.hpp"

#include <gtest/gtest.h>

#include <ostream>
#include <cstdint>
#include <limits>
#include <string>

namespace hydro::time_text {
namespace {

struct Shown {
  const char* name;
  std::int64_t wall_ms;
  const char* text;
};
// ctest lists a case by this, not as a dump of its bytes.
void PrintTo(const Shown& c, std::ostream* os) { *os << c.name; }

class TimeText : public testing::TestWithParam<Shown> {};

TEST_P(TimeText, FormatsAndParsesBack) {
  EXPECT_EQ(iso8601_utc(GetParam().wall_ms), GetParam().text);
  EXPECT_EQ(parse_iso8601_utc(GetParam().text), GetParam().wall_ms);
}

INSTANTIATE_TEST_SUITE_P(
    Times, TimeText,
    testing::Values(Shown{"epoch", 0, "1970-01-01T00:00:00.000Z"},
                    Shown{"before_epoch", -1, "1969-12-31T23:59:59.999Z"},
                    Shown{"milliseconds", 1714557600250, "2024-05-01T10:00:00.250Z"},
                    Shown{"leap_day", 1709209845123, "2024-02-29T12:30:45.123Z"},
                    Shown{"leap_century", 951782400123, "2000-02-29T00:00:00.123Z"},
                    Shown{"end_of_2099", 4102444799000, "2099-12-31T23:59:59.000Z"},
                    Shown{"year_end", 1735689599999, "2024-12-31T23:59:59.999Z"},
                    Shown{"year_9999", 253402300799999, "9999-12-31T23:59:59.999Z"}),
    [](const testing::TestParamInfo<Shown>& i) { return std::string(i.param.name); });

TEST(TimeText, ExtremesDoNotOverflow) {
  for (const std::int64_t ms : {std::numeric_limits<std::int64_t>::min(), std::numeric_limits<std::int64_t>::max()}) {
    const std::string text = iso8601_utc(ms);
    EXPECT_GE(text.size(), 24U) << text;
    EXPECT_EQ(text.back(), 'Z') << text;
  }
}

TEST(TimeText, ParsesOnlyTheWrittenForms) {
  EXPECT_EQ(parse_iso8601_utc("2024-05-01T10:00:00Z"), 1714557600000);
  for (const char* bad : {"", "2024-05-01 10:00:00", "2024-02-30T10:00:00Z", "2024-05-01T24:00:00Z",
                          "2024-05-01T10:00:00.25Z", "2024-05-01T10:00:00.250", "2024-05-01T10:00:00.250Zx"})
    EXPECT_EQ(parse_iso8601_utc(bad), std::nullopt) << bad;
}

}  // namespace
}  // namespace hydro::time_text
