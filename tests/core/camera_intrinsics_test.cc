#include "core/camera_intrinsics.h"

#include <gtest/gtest.h>

namespace fr {
namespace {

TEST(CameraIntrinsicsTest, DefaultOptionsAreValid) {
  EXPECT_TRUE(CameraIntrinsics{}.Validate().ok());
}

TEST(CameraIntrinsicsTest, PresetsMatchPublishedValues) {
  const auto icl = IntrinsicsPreset("icl");
  ASSERT_TRUE(icl.ok());
  EXPECT_DOUBLE_EQ(icl->fx, 481.2);
  EXPECT_DOUBLE_EQ(icl->fy, 480.0);
  EXPECT_DOUBLE_EQ(icl->cx, 319.5);
  EXPECT_DOUBLE_EQ(icl->cy, 239.5);
  const auto fr1 = IntrinsicsPreset("fr1");
  ASSERT_TRUE(fr1.ok());
  EXPECT_DOUBLE_EQ(fr1->fx, 517.3);
  EXPECT_TRUE(fr1->HasDistortion());
  EXPECT_FALSE(IntrinsicsPreset("fr9").ok());
}

TEST(CameraIntrinsicsTest, ParsesValues) {
  const auto k = ParseIntrinsicsValues("525,525,319.5,239.5");
  ASSERT_TRUE(k.ok()) << k.status();
  EXPECT_DOUBLE_EQ(k->cx, 319.5);
  const auto d = ParseIntrinsicsValues("500 500 320 240 0.1 -0.2 0.001 0.002");
  ASSERT_TRUE(d.ok());
  EXPECT_DOUBLE_EQ(d->p2, 0.002);
}

TEST(CameraIntrinsicsTest, RejectsBadValuesNamingThem) {
  const auto bad = ParseIntrinsicsValues("525,abc,319.5,239.5");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("'abc'"), std::string::npos);
  EXPECT_FALSE(ParseIntrinsicsValues("525,525,319.5").ok());
  const auto neg = ParseIntrinsicsValues("-1,525,319.5,239.5");
  ASSERT_FALSE(neg.ok());
  EXPECT_NE(neg.status().message().find("fx"), std::string::npos);
}

}  // namespace
}  // namespace fr
