// The renderer's view and projection matrices: camera-convention poses (x right, y down,
// z forward) to OpenGL clip space, checked on points whose images are known.
#include <cmath>

#include <gtest/gtest.h>

#include "user_client/render/point_renderer.h"

namespace fr::gl {
namespace {

Eigen::Vector3f Ndc(const Eigen::Matrix4f& pv, const Eigen::Vector3f& p_world) {
  const Eigen::Vector4f clip = pv * p_world.homogeneous();
  return clip.head<3>() / clip.w();
}

TEST(PointRendererMathTest, ViewAndProjectionMapKnownPointsToNdc) {
  const float fov = 60.0f, aspect = 1.5f, near_m = 0.1f, far_m = 20.0f;
  Eigen::Isometry3f eye = Eigen::Isometry3f::Identity();
  eye.translation() = Eigen::Vector3f(1.0f, 2.0f, 3.0f);
  const Eigen::Matrix4f pv = ProjectionGl(fov, aspect, near_m, far_m) * ViewMatrixGl(eye);
  const Eigen::Vector3f ahead = eye.translation() + Eigen::Vector3f(0, 0, 5);
  EXPECT_NEAR(Ndc(pv, ahead).x(), 0.0f, 1e-6f);
  EXPECT_NEAR(Ndc(pv, ahead).y(), 0.0f, 1e-6f);
  // The near and far planes are NDC z = -1 and +1.
  EXPECT_NEAR(Ndc(pv, eye.translation() + Eigen::Vector3f(0, 0, near_m)).z(), -1.0f, 1e-4f);
  EXPECT_NEAR(Ndc(pv, eye.translation() + Eigen::Vector3f(0, 0, far_m)).z(), 1.0f, 1e-4f);
  // Half the vertical field of view up (camera y is down) is the top edge, NDC y = +1; the same
  // angle to the right is inside the wider horizontal field: x = 1 / aspect.
  const float t = std::tan(30.0f * static_cast<float>(M_PI) / 180.0f);
  EXPECT_NEAR(Ndc(pv, eye.translation() + Eigen::Vector3f(0, -t * 4, 4)).y(), 1.0f, 1e-5f);
  EXPECT_NEAR(Ndc(pv, eye.translation() + Eigen::Vector3f(t * 4, 0, 4)).x(), 1.0f / aspect, 1e-5f);
}

}  // namespace
}  // namespace fr::gl
