#include "bench/statistics.h"

#include <cmath>

#include <gtest/gtest.h>

namespace fr::bench {
namespace {

TEST(StatisticsTest, StudentTMatchesTableValues) {
  // Two-sided critical values from any t table.
  EXPECT_NEAR(StudentTwoSidedP(2.228, 10), 0.05, 5e-4);
  EXPECT_NEAR(StudentTwoSidedP(3.169, 10), 0.01, 1e-4);
  EXPECT_NEAR(StudentTwoSidedP(2.086, 20), 0.05, 5e-4);
  EXPECT_NEAR(StudentTwoSidedP(1.960, 1e6), 0.05, 5e-4);
  EXPECT_NEAR(StudentTwoSidedP(0.0, 5), 1.0, 1e-12);
  EXPECT_NEAR(RegularisedIncompleteBeta(2, 3, 0.4), 0.5248, 1e-4);
}

TEST(StatisticsTest, WelchTestOnTheTextbookExample) {
  // Welch's t-test, example 1 of its Wikipedia article: t = -2.46, df = 24.99, p = 0.021.
  const std::vector<double> a = {27.5, 21.0, 19.0, 23.6, 17.0, 17.9, 16.9, 20.1,
                                 21.9, 22.6, 23.1, 19.6, 19.0, 21.7, 21.4};
  const std::vector<double> b = {27.1, 22.0, 20.8, 23.4, 23.4, 23.5, 25.8, 22.0,
                                 24.8, 20.2, 21.9, 22.1, 22.9, 20.5, 24.4};
  const TTest r = WelchTTest(a, b);
  ASSERT_TRUE(r.valid);
  EXPECT_NEAR(r.t, -2.4554, 1e-3);
  EXPECT_NEAR(r.df, 24.9885, 1e-3);
  EXPECT_NEAR(r.p, 0.021, 1e-3);
  EXPECT_FALSE(WelchTTest({1.0}, b).valid);
}

TEST(StatisticsTest, DescribeComputesMeanSdMedianAndP95) {
  const Describe d = Summarise({1, 2, 3, 4, 5});
  EXPECT_DOUBLE_EQ(d.mean, 3);
  EXPECT_NEAR(d.sd, std::sqrt(2.5), 1e-12);
  EXPECT_DOUBLE_EQ(d.median, 3);
  EXPECT_NEAR(d.p95, 4.8, 1e-12);
}

}  // namespace
}  // namespace fr::bench
