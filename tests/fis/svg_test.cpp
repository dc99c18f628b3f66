// The SVG helper behind the plots: ticks people can read, valid markup.
#include <gtest/gtest.h>

#include "hydro/common/svg.hpp"

namespace {

using hydro::svg::nice_ticks;

TEST(Svg, NiceTicks) {
  struct Case {
    double lo, hi;
    int approx;
    std::vector<double> ticks;
  };
  const Case cases[] = {
      {0, 14, 7, {0, 2, 4, 6, 8, 10, 12, 14}},
      {0, 2000, 5, {0, 500, 1000, 1500, 2000}},
      {0, 1.05, 5, {0, 0.25, 0.5, 0.75, 1}},
      {0, 1.05, 3, {0, 0.5, 1}},
      {-3000, 3000, 6, {-3000, -2000, -1000, 0, 1000, 2000, 3000}},
      {5.3, 6.9, 4, {5.5, 6, 6.5}},
  };
  for (const auto& c : cases) {
    const auto t = nice_ticks(c.lo, c.hi, c.approx);
    ASSERT_EQ(t.size(), c.ticks.size()) << c.lo << ".." << c.hi;
    for (std::size_t i = 0; i < t.size(); ++i) EXPECT_NEAR(t[i], c.ticks[i], 1e-9);
  }
  EXPECT_EQ(hydro::svg::format_number(0.5, 0.25), "0.50");
  EXPECT_EQ(hydro::svg::format_number(1500, 500), "1500");
}

TEST(Svg, EscapesTextAndMapsData) {
  hydro::svg::Document doc(100, 100);
  hydro::svg::Plot plot(doc, 10, 10, 80, 80, {0, 10}, {0, 1});
  EXPECT_DOUBLE_EQ(plot.px(5), 50);
  EXPECT_DOUBLE_EQ(plot.py(1), 10);  // y grows upwards
  doc.text(1, 1, "a < b & \"c\"");
  const std::string s = doc.str();
  EXPECT_NE(s.find("a &lt; b &amp; &quot;c&quot;"), std::string::npos);
  EXPECT_EQ(s.rfind("<?xml", 0), 0u);
  EXPECT_NE(s.find("</svg>"), std::string::npos);
  EXPECT_EQ(hydro::svg::viridis(-1).hex(), "#440154");
  EXPECT_EQ(hydro::svg::viridis(2).hex(), "#fde725");
}

}  // namespace
