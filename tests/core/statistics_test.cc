#include "core/statistics.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

namespace fr {
namespace {

TEST(StatisticsTest, StudentTMatchesTableValues) {
  // Two-sided critical values from any t table.
  EXPECT_NEAR(StudentTwoSidedP(2.228, 10), 0.05, 5e-4);
  EXPECT_NEAR(StudentTwoSidedP(3.169, 10), 0.01, 1e-4);
  EXPECT_NEAR(StudentTwoSidedP(2.086, 20), 0.05, 5e-4);
  EXPECT_NEAR(StudentTwoSidedP(1.960, 1e6), 0.05, 5e-4);
  EXPECT_NEAR(StudentTwoSidedP(0.0, 5), 1.0, 1e-12);
  EXPECT_NEAR(StudentTwoSidedP(-2.228, 10), 0.05, 5e-4);  // two-sided: symmetric
  EXPECT_DOUBLE_EQ(StudentTwoSidedP(std::nan(""), 10), 1.0);
}

TEST(StatisticsTest, WelchTestOnTheTextbookExample) {
  // Welch's t-test, example 1 of its Wikipedia article: t = -2.46, df = 24.99, p = 0.021.
  const std::vector<double> a = {27.5, 21.0, 19.0, 23.6, 17.0, 17.9, 16.9, 20.1,
                                 21.9, 22.6, 23.1, 19.6, 19.0, 21.7, 21.4};
  const std::vector<double> b = {27.1, 22.0, 20.8, 23.4, 23.4, 23.5, 25.8, 22.0,
                                 24.8, 20.2, 21.9, 22.1, 22.9, 20.5, 24.4};
  const WelchTTestResult r = WelchTTest(a, b);
  ASSERT_TRUE(r.valid);
  EXPECT_NEAR(r.t, -2.4554, 1e-3);
  EXPECT_NEAR(r.df, 24.9885, 1e-3);
  EXPECT_NEAR(r.p, 0.021, 1e-3);
  EXPECT_FALSE(WelchTTest({1.0}, b).valid);
}

TEST(StatisticsTest, QuantilesInterpolateBetweenOrderStatistics) {
  // Type 7: the median of an even count is the mean of the two middle values, and the
  // input order does not matter.
  EXPECT_DOUBLE_EQ(Median({4, 1, 3, 2}), 2.5);
  EXPECT_DOUBLE_EQ(Quantile({10, 0}, 0.25), 2.5);
  EXPECT_DOUBLE_EQ(Quantile({7}, 0.95), 7);
  EXPECT_DOUBLE_EQ(Median({}), 0);
  EXPECT_DOUBLE_EQ(QuantileOfSorted({1, 2, 3}, 1.5), 3);  // q clamped to [0, 1]
}

TEST(StatisticsTest, SummariseComputesMeanSdMedianAndP95) {
  const Summary d = Summarise({5, 1, 4, 2, 3});
  EXPECT_DOUBLE_EQ(d.mean, 3);
  EXPECT_NEAR(d.sd, std::sqrt(2.5), 1e-12);
  EXPECT_DOUBLE_EQ(d.median, 3);
  EXPECT_NEAR(d.p95, 4.8, 1e-12);
  EXPECT_DOUBLE_EQ(d.min, 1);
  EXPECT_DOUBLE_EQ(d.max, 5);
  EXPECT_EQ(d.n, 5u);
}

// Issue 37 L8: the client kept every frame's record for the whole run. A RunningSummary holds
// at most its capacity: exact up to it, exact counts and moments beyond, sampled quantiles.
TEST(StatisticsTest, ARunningSummaryIsExactUpToItsCapacityAndBoundedBeyond) {
  RunningSummary small(1000);
  std::vector<double> values;
  for (int i = 0; i < 1000; ++i) {
    values.push_back(std::fmod(i * 37.0, 101.0));
    small.Add(values.back());
  }
  const Summary exact = Summarise(values);
  const Summary running = small.summary();
  EXPECT_TRUE(small.exact());
  EXPECT_EQ(running.n, exact.n);
  EXPECT_EQ(running.median, exact.median);
  EXPECT_EQ(running.p95, exact.p95);
  EXPECT_EQ(running.mean, exact.mean);

  // 200 times the capacity of a uniform ramp 0..1: n, mean, min, max exact, the quantiles
  // within 2 % of the range.
  RunningSummary big(1000);
  constexpr int kN = 200'000;
  for (int i = 0; i < kN; ++i) big.Add(static_cast<double>((i * 7919) % kN) / (kN - 1));
  const Summary b = big.summary();
  EXPECT_FALSE(big.exact());
  EXPECT_EQ(b.n, static_cast<std::size_t>(kN));
  EXPECT_NEAR(b.mean, 0.5, 1e-9);
  EXPECT_EQ(b.min, 0.0);
  EXPECT_EQ(b.max, 1.0);
  EXPECT_NEAR(b.median, 0.5, 0.02);
  EXPECT_NEAR(b.p95, 0.95, 0.02);
  EXPECT_NEAR(b.sd, std::sqrt(1.0 / 12.0), 1e-3);
}

}  // namespace
}  // namespace fr
