// RateLimit: the token bucket remote commands pass before they run.
#include <gtest/gtest.h>

#include "hydro/app/rate_limit.hpp"

namespace hydro::app {
namespace {

TEST(RateLimit, ABurstPassesThenTheRateHolds) {
  RateLimit limit(10, 20);
  int passed = 0;
  for (int i = 0; i < 1500; ++i) passed += limit.allow(1'000) ? 1 : 0;  // a flood, all at once
  EXPECT_EQ(passed, 20);
  EXPECT_FALSE(limit.allow(1'050));  // half a token
  EXPECT_EQ(limit.ms_until_next(), 50);
  EXPECT_TRUE(limit.allow(1'100));   // one token back after 100 ms
  EXPECT_FALSE(limit.allow(1'100));
  // Ten seconds of quiet refill the burst, not more.
  passed = 0;
  for (int i = 0; i < 100; ++i) passed += limit.allow(60'000) ? 1 : 0;
  EXPECT_EQ(passed, 20);
}

TEST(RateLimit, AClockThatGoesBackRefillsNothing) {
  RateLimit limit(10, 1);
  EXPECT_TRUE(limit.allow(5'000));
  EXPECT_FALSE(limit.allow(1'000));
  EXPECT_FALSE(limit.allow(1'050));  // 50 ms after the step back: half a token
  EXPECT_TRUE(limit.allow(1'100));
}

}  // namespace
}  // namespace hydro::app
