#include "core/hot_path_math.h"

#include <cmath>

#include <gtest/gtest.h>

namespace fr {
namespace {

TEST(HotPathMathTest, AcosOfUnitIsWithinItsBoundOfStdAcos) {
  double worst = 0.0;
  for (int i = 0; i <= 100000; ++i) {
    const double x = i / 100000.0;
    worst = std::max(worst, std::abs(AcosOfUnit(x) - std::acos(x)));
  }
  EXPECT_LT(worst, 3e-8);
  EXPECT_EQ(AcosOfUnit(1.0), 0.0);
}

TEST(HotPathMathTest, RoundToIntRoundsHalvesAwayFromZeroLikeLround) {
  for (double x : {-2.5, -1.5, -0.5, -0.49, 0.0, 0.49, 0.5, 1.5, 2.5, 639.7, -3.2}) {
    EXPECT_EQ(RoundToInt(x), std::lround(x)) << x;
    EXPECT_EQ(RoundToInt(static_cast<float>(x)), std::lround(static_cast<float>(x))) << x;
  }
}

}  // namespace
}  // namespace fr
