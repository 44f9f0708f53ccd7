// SplitMix64 against the reference implementation's outputs, its streams, and Boost's ziggurat
// normal drawing from it (the depth-noise model's draws): moments and tails of N(0, 1).
#include "core/splitmix64.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <boost/random/normal_distribution.hpp>

namespace fr {
namespace {

TEST(SplitMix64Test, MatchesTheReferenceSequence) {
  // splitmix64.c (Vigna), state 1234567.
  SplitMix64 g(1234567);
  EXPECT_EQ(g(), 6457827717110365317ull);
  EXPECT_EQ(g(), 3203168211198807973ull);
  EXPECT_EQ(g(), 9817491932198370423ull);
}

TEST(SplitMix64Test, StreamsAreTheSameForTheSameKeyAndCounterAndDifferOtherwise) {
  SplitMix64 a = SplitMix64::Stream(7, 100), b = SplitMix64::Stream(7, 100);
  SplitMix64 c = SplitMix64::Stream(7, 101), d = SplitMix64::Stream(8, 100);
  const auto first = a();
  EXPECT_EQ(first, b());
  EXPECT_NE(first, c());
  EXPECT_NE(first, d());
}

TEST(SplitMix64Test, NormalDrawsOverStreamsHaveTheMomentsAndTailsOfAStandardNormal) {
  boost::random::normal_distribution<double> normal;
  const int n = 400000;
  double sum = 0, sum2 = 0, sum4 = 0;
  int beyond2 = 0, beyond3 = 0;
  for (int i = 0; i < n; ++i) {
    SplitMix64 g = SplitMix64::Stream(42, static_cast<std::uint64_t>(i / 3));
    for (int skip = 0; skip < i % 3; ++skip) (void)normal(g);  // the 1st, 2nd, 3rd of a stream
    const double x = normal(g);
    ASSERT_TRUE(std::isfinite(x));
    sum += x, sum2 += x * x, sum4 += x * x * x * x;
    beyond2 += std::abs(x) > 2.0;
    beyond3 += std::abs(x) > 3.0;
  }
  const double mean = sum / n, var = sum2 / n - mean * mean;
  EXPECT_NEAR(mean, 0.0, 5.0 / std::sqrt(n));
  EXPECT_NEAR(var, 1.0, 5.0 * std::sqrt(2.0 / n));
  EXPECT_NEAR(sum4 / n, 3.0, 5.0 * std::sqrt(96.0 / n));  // kurtosis of N(0,1); Var(x⁴) = 96
  // P(|x| > 2) = 0.0455, P(|x| > 3) = 0.0027 (binomial deviation bounds, 5 σ).
  EXPECT_NEAR(beyond2, 0.0455 * n, 5.0 * std::sqrt(0.0455 * n));
  EXPECT_NEAR(beyond3, 0.0027 * n, 5.0 * std::sqrt(0.0027 * n));
}

}  // namespace
}  // namespace fr
