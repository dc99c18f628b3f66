// LoopLag: the loop's lateness figures in status.
#include <gtest/gtest.h>

#include "hydro/app/loop_lag.hpp"

namespace hydro::app {
namespace {

TEST(LoopLag, FiguresOfASteadyLoopWithOneStall) {
  LoopLag lag;
  EXPECT_EQ(lag.to_json()["p99_ms"], 0);
  for (int i = 0; i < 990; ++i) lag.record(0.4);
  for (int i = 0; i < 9; ++i) lag.record(12.2);
  lag.record(6500);  // a SIGSTOP
  const auto j = lag.to_json();
  EXPECT_EQ(j["samples"], 1000);
  EXPECT_EQ(j["max_ms"], 6500);
  EXPECT_EQ(j["over_100ms"], 1);
  EXPECT_EQ(lag.quantile_ms(0.5), 1);     // 1 ms buckets, rounded up
  EXPECT_EQ(lag.quantile_ms(0.99), 1);
  EXPECT_EQ(lag.quantile_ms(0.995), 13);
  EXPECT_EQ(lag.quantile_ms(1.0), 6500);  // past the last bucket: the max itself
}

TEST(LoopLag, ATimerRunEarlyCountsAsOnTime) {
  LoopLag lag;
  lag.record(-3);
  EXPECT_EQ(lag.max_ms(), 0);
  EXPECT_EQ(lag.quantile_ms(0.99), 0);
}

}  // namespace
}  // namespace hydro::app
