#include <cmath>

#include <gtest/gtest.h>

#include "foveation/acuity.h"
#include "foveation/condition.h"
#include "foveation/foveated_sampler.h"

namespace fr::foveation {
namespace {

TEST(AcuityTest, SmallAngleSpacingMatchesTheExactForm) {
  for (const double slope : {0.022, 0.034}) {
    AcuityModel acuity;
    acuity.slope = slope;
    const SmallAngleSpacing fast(acuity);
    for (const double e_deg : {0.0, 5.0, 30.0, 90.0, 180.0}) {
      const double exact = acuity.SpacingM(2.0, e_deg);
      const double approx = fast.SpacingM(2.0f, static_cast<float>(e_deg * M_PI / 180.0));
      // tan x = x within 0.4 % up to MAR = 6.1° (slope 0.034 at 180°), 0.16 % at 0.022.
      EXPECT_NEAR(approx / exact, 1.0, slope < 0.03 ? 1.7e-3 : 4e-3)
          << "slope " << slope << " E " << e_deg;
    }
  }
  // The banded chain is the same equation: v0 = s(d0, 0).
  EXPECT_DOUBLE_EQ(BaseVoxelSizeM(AcuityModel{}, 1.5), AcuityModel{}.SpacingM(1.5, 0.0));
}

TEST(AcuityTest, DefaultOptionsAreValid) {
  EXPECT_TRUE(AcuityModel{}.Validate().ok());
  EXPECT_TRUE(FoveationOptions{}.Validate().ok());
  EXPECT_DOUBLE_EQ(AcuityModel{}.slope, 0.022);
  EXPECT_DOUBLE_EQ(AcuityModel{}.mar0_deg, 1.0 / 60.0);
}

TEST(AcuityTest, MarIsLinearInEccentricity) {
  const AcuityModel a;
  EXPECT_DOUBLE_EQ(a.MarDeg(0.0), 1.0 / 60.0);
  EXPECT_DOUBLE_EQ(a.MarDeg(10.0), 0.22 + 1.0 / 60.0);
  EXPECT_DOUBLE_EQ(a.MarDeg(60.0), 1.32 + 1.0 / 60.0);
  AcuityModel steep;
  steep.slope = 0.034;
  EXPECT_TRUE(steep.Validate().ok());
  steep.slope = 0.05;
  const Status s = steep.Validate();
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("0.022"), std::string::npos);
}

TEST(AcuityTest, VoxelChainFollowsMarRatios) {
  const AcuityModel a;
  const double d0 = 2.0;
  const double v0 = BaseVoxelSizeM(a, d0);
  EXPECT_DOUBLE_EQ(v0, 2.0 * std::tan(M_PI / 180.0 / 60.0));
  // v_n = (MAR_n / MAR_{n-1}) v_{n-1} for the F3 chain of inner edges 5, 8, 18, 30, 60.
  const double edges[] = {0, 5, 8, 18, 30, 60};
  double previous = v0;
  for (int n = 1; n < 6; ++n) {
    const double vn = ChainedVoxelSizeM(a, v0, edges[n]);
    EXPECT_NEAR(vn / previous, a.MarDeg(edges[n]) / a.MarDeg(edges[n - 1]), 1e-12);
    previous = vn;
  }
}

TEST(AcuityTest, RepresentativeEccentricity) {
  EXPECT_DOUBLE_EQ(RepresentativeEccentricityDeg(8, 18, EccentricitySample::kInnerEdge), 8);
  EXPECT_DOUBLE_EQ(RepresentativeEccentricityDeg(8, 18, EccentricitySample::kMidpoint), 13);
  EXPECT_DOUBLE_EQ(RepresentativeEccentricityDeg(8, 18, EccentricitySample::kOuterEdge), 18);
  EXPECT_EQ(*EccentricitySampleFromString("mid"), EccentricitySample::kMidpoint);
  EXPECT_FALSE(EccentricitySampleFromString("centre").ok());
}

TEST(ConditionTest, ThesisConditions) {
  const auto f1 = ParseCondition("F1");
  ASSERT_TRUE(f1.ok());
  EXPECT_EQ(f1->bounds_deg, (std::vector<double>{5, 8, 18}));
  EXPECT_EQ(ParseCondition("f2")->bounds_deg, (std::vector<double>{5, 8, 18, 30}));
  EXPECT_EQ(ParseCondition("F3")->bounds_deg, (std::vector<double>{5, 8, 18, 30, 60}));
  EXPECT_EQ(ParseCondition("F0")->kind, ConditionKind::kUniform);
  EXPECT_EQ(ParseCondition("FREF")->kind, ConditionKind::kReference);
  EXPECT_EQ(ParseCondition("continuous")->kind, ConditionKind::kContinuous);
  EXPECT_EQ(ThesisConditions().size(), 5u);
}

TEST(ConditionTest, CustomBoundsAndErrors) {
  const auto c = ParseCondition("5,8,18,30");
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->kind, ConditionKind::kBanded);
  EXPECT_EQ(c->banded_region_count(), 5);
  EXPECT_FALSE(ParseCondition("5,4").ok());
  EXPECT_FALSE(ParseCondition("5,95").ok());
  const auto bad = ParseCondition("F9");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("F9"), std::string::npos);
}

// Issue 37 L1: `auto:` was parsed recursively, a level per prefix, before authentication.
TEST(ConditionTest, AutoTakesOneLevelOnly) {
  const auto one = ParseCondition("auto:F2");
  ASSERT_TRUE(one.ok()) << one.status();
  EXPECT_TRUE(one->adaptive);
  EXPECT_EQ(one->name, "auto:F2");
  std::string deep;
  for (int i = 0; i < 818; ++i) deep += "auto:";
  deep += "F2";
  for (const std::string& text : {std::string("auto:auto:F2"), std::string("AUTO:auto"), deep}) {
    const auto refused = ParseCondition(text);
    ASSERT_FALSE(refused.ok()) << text;
    EXPECT_NE(refused.status().message().find("not another auto"), std::string::npos)
        << refused.status();
    EXPECT_LT(refused.status().message().size(), 200u) << "the error echoes the whole text";
  }
}

TEST(ConditionTest, RestRegionUsesTheFarPeripheralMar) {
  // F1's rest (> 18°) is sampled with the far-peripheral voxel: its range is [60, 110].
  const Condition f1 = *ParseCondition("F1");
  double lo, hi;
  f1.RegionRangeDeg(3, &lo, &hi);
  EXPECT_DOUBLE_EQ(lo, 60.0);
  EXPECT_DOUBLE_EQ(hi, 110.0);
  f1.RegionRangeDeg(1, &lo, &hi);
  EXPECT_DOUBLE_EQ(lo, 5.0);
  EXPECT_DOUBLE_EQ(hi, 8.0);
  const FoveatedSampler sampler(FoveationOptions{});
  const double d0 = 1.5;
  const AcuityModel a;
  EXPECT_NEAR(sampler.BandVoxelSizeM(f1, 3, d0),
              BaseVoxelSizeM(a, d0) * a.MarDeg(60.0) / a.MarDeg(0.0), 1e-15);
  EXPECT_NEAR(sampler.BandVoxelSizeM(*ParseCondition("F0"), 0, d0),
              sampler.BandVoxelSizeM(f1, 3, d0), 1e-15);
}

}  // namespace
}  // namespace fr::foveation
