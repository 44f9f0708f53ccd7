#include "core/camera_intrinsics.h"

#include <gtest/gtest.h>

#include "core/camera_geometry.h"

namespace fr {
namespace {

TEST(CameraGeometryTest, ProjectionAndRayAreInverse) {
  const PinholeProjection camera(*IntrinsicsPreset("7scenes"));
  const Eigen::Vector3f p(0.3f, -0.2f, 1.7f);
  const Eigen::Vector2f px = camera.Project(p);
  EXPECT_NEAR((camera.Unproject(px.x(), px.y(), p.z()) - p).norm(), 0.0f, 1e-5f);
  EXPECT_NEAR(camera.PixelsAt(camera.PixelSizeAt(2.0f), 2.0f), 1.0f, 1e-6f);
}

TEST(CameraGeometryTest, RayTableOfAPinholeCameraIsThePinholeRay) {
  CameraIntrinsics k = *IntrinsicsPreset("icl");
  k.width = 64, k.height = 48, k.cx = 31.5, k.cy = 23.5;
  const RayTable rays(k);
  const PinholeProjection camera(k);
  for (int v = 0; v < k.height; v += 7) {
    for (int u = 0; u < k.width; u += 5) {
      const std::size_t i = rays.Index(u, v);
      ASSERT_TRUE(rays.valid(i));
      const Eigen::Vector3f ray = camera.Ray(static_cast<float>(u), static_cast<float>(v));
      EXPECT_NEAR(rays.x(i), ray.x(), 1e-6f);
      EXPECT_NEAR(rays.y(i), ray.y(), 1e-6f);
    }
  }
}

TEST(CameraGeometryTest, RayTableUndistortsAndRefusesFoldedPixels) {
  // TUM fr1: k2 = -0.95 folds the model inside the image corners (MaxValidRadius2 = 0.55).
  const CameraIntrinsics k = *IntrinsicsPreset("fr1");
  const RayTable rays(k);
  std::size_t refused = 0;
  for (int v = 0; v < k.height; v += 4) {
    for (int u = 0; u < k.width; u += 4) {
      const std::size_t i = rays.Index(u, v);
      if (!rays.valid(i)) {
        ++refused;
        continue;
      }
      // The ray distorts back onto its pixel.
      const Eigen::Vector2d d = DistortNormalised(k, Eigen::Vector2d(rays.x(i), rays.y(i)));
      EXPECT_NEAR(d.x() * k.fx + k.cx, u, 1e-3);
      EXPECT_NEAR(d.y() * k.fy + k.cy, v, 1e-3);
    }
  }
  EXPECT_GT(refused, 0u);                          // the corners (about 8 % of the pixels)
  EXPECT_LT(refused, std::size_t{160 * 120 / 8});  // but not the interior
  EXPECT_TRUE(rays.valid(rays.Index(320, 240)));
}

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
  // Not-a-number passes a "< 0" test: it must fail the checks all the same.
  const auto nan_centre = ParseIntrinsicsValues("525,525,nan,239.5");
  ASSERT_FALSE(nan_centre.ok());
  EXPECT_NE(nan_centre.status().message().find("principal point"), std::string::npos);
  const auto nan_k1 = ParseIntrinsicsValues("525,525,319.5,239.5,nan,0,0,0");
  ASSERT_FALSE(nan_k1.ok());
  EXPECT_NE(nan_k1.status().message().find("distortion"), std::string::npos);
}

}  // namespace
}  // namespace fr
