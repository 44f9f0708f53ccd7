// Colour-to-depth registration: a colour camera beside the depth camera (other focal length,
// a baseline) sees a textured plane; registered onto the depth pixels, the colour must be the
// plane's colour at the point each depth pixel measures.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "remote_server/sources/colour_registration.h"
#include "remote_server/sources/source_factory.h"
#include "tests/support/test_support.h"

namespace fr {
namespace {

constexpr double kPlaneZ = 1.6;  // metres, facing both cameras

// The plane's texture at a point (x, y) of the depth camera's frame: two smooth ramps, so that a
// misplaced sample shows as a value error proportional to the distance it is off.
cv::Vec3b PlaneColour(double x, double y) {
  const auto channel = [](double v) {
    return static_cast<unsigned char>(std::lround(std::clamp(128.0 + 90.0 * v, 0.0, 255.0)));
  };
  return {channel(x), channel(y), 60};
}

CameraIntrinsics DepthCamera() {
  CameraIntrinsics k;
  k.fx = k.fy = 585.0;
  k.cx = 320.0, k.cy = 240.0;
  return k;
}

// The colour camera's image of the plane: each colour pixel's ray, from the colour camera's
// centre, hits the plane somewhere; that point's texture.
cv::Mat RenderColour(const ColourCamera& c) {
  const Eigen::Isometry3d T_depth_colour = c.T_colour_depth.inverse();
  const Eigen::Vector3d centre = T_depth_colour.translation();
  cv::Mat rgb(c.intrinsics.height, c.intrinsics.width, CV_8UC3);
  for (int v = 0; v < rgb.rows; ++v) {
    for (int u = 0; u < rgb.cols; ++u) {
      const Eigen::Vector2d n = PixelToNormalised(c.intrinsics, u, v);
      const Eigen::Vector3d dir = T_depth_colour.linear() * Eigen::Vector3d(n.x(), n.y(), 1.0);
      const double s = (kPlaneZ - centre.z()) / dir.z();
      const Eigen::Vector3d p = centre + s * dir;
      rgb.at<cv::Vec3b>(v, u) = PlaneColour(p.x(), p.y());
    }
  }
  return rgb;
}

// Largest per-channel error against the plane's true colour over the depth pixels.
int WorstError(const cv::Mat& rgb, const CameraIntrinsics& depth) {
  int worst = 0;
  for (int v = 0; v < rgb.rows; ++v) {
    for (int u = 0; u < rgb.cols; ++u) {
      const Eigen::Vector2d n = PixelToNormalised(depth, u, v);
      const cv::Vec3b want = PlaneColour(n.x() * kPlaneZ, n.y() * kPlaneZ);
      const cv::Vec3b got = rgb.at<cv::Vec3b>(v, u);
      for (int ch = 0; ch < 3; ++ch) worst = std::max(worst, std::abs(got[ch] - want[ch]));
    }
  }
  return worst;
}

TEST(ColourRegistrationTest, TheKinectsColourLandsOnTheDepthPixelsThatMeasuredIt) {
  const CameraIntrinsics depth = DepthCamera();
  const ColourCamera colour = SevenScenesKinectColourCamera();
  const cv::Mat raw = RenderColour(colour);
  const cv::Mat depth_m(depth.height, depth.width, CV_32FC1, cv::Scalar(kPlaneZ));
  // Read as if registered, the colour is far off: 60 px of focal length and 2.6 cm of baseline.
  EXPECT_GT(WorstError(raw, depth), 10);
  const ColourRegistration registration(depth, colour);
  auto registered = registration.Apply(raw, depth_m, "frame");
  ASSERT_TRUE(registered.ok()) << registered.status();
  EXPECT_EQ(registered->size(), depth_m.size());
  // One step of each 8-bit ramp is 1/90 m; bilinear sampling of a rounded ramp stays within 1.
  EXPECT_LE(WorstError(*registered, depth), 1);
}

TEST(ColourRegistrationTest, PixelsWithoutDepthTakeTheFramesMedianDepth) {
  const CameraIntrinsics depth = DepthCamera();
  const ColourCamera colour = SevenScenesKinectColourCamera();
  cv::Mat depth_m(depth.height, depth.width, CV_32FC1, cv::Scalar(kPlaneZ));
  depth_m(cv::Rect(100, 100, 200, 150)).setTo(0.0f);  // a hole: its colour from the median depth
  const ColourRegistration registration(depth, colour);
  auto registered = registration.Apply(RenderColour(colour), depth_m, "frame");
  ASSERT_TRUE(registered.ok()) << registered.status();
  EXPECT_LE(WorstError(*registered, depth), 1);
}

TEST(ColourRegistrationTest, TheSameCameraChangesNothing) {
  CameraIntrinsics depth = DepthCamera();
  depth.width = 64, depth.height = 48, depth.cx = 32, depth.cy = 24;
  ColourCamera same;
  same.intrinsics = depth;
  cv::Mat rgb(48, 64, CV_8UC3);
  cv::randu(rgb, 0, 255);
  const cv::Mat depth_m(48, 64, CV_32FC1, cv::Scalar(2.0));
  auto registered = ColourRegistration(depth, same).Apply(rgb, depth_m, "frame");
  ASSERT_TRUE(registered.ok()) << registered.status();
  EXPECT_EQ(cv::norm(*registered, rgb, cv::NORM_INF), 0.0);
}

TEST(ColourRegistrationTest, AnImageOfTheWrongSizeIsNamed) {
  const CameraIntrinsics depth = DepthCamera();
  const ColourRegistration registration(depth, SevenScenesKinectColourCamera());
  const cv::Mat depth_m(depth.height, depth.width, CV_32FC1, cv::Scalar(1.0));
  auto r = registration.Apply(cv::Mat(240, 320, CV_8UC3, cv::Scalar::all(0)), depth_m,
                              "frame-000007.color.png");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("frame-000007.color.png"), std::string::npos) << r.status();
  EXPECT_NE(r.status().message().find("320x240"), std::string::npos) << r.status();
}

// A 7-Scenes folder reads its colour registered by default, as stored with colour=registered;
// the other formats refuse colour=kinect1 (their colour is registered already).
TEST(ColourRegistrationTest, SevenScenesRegistersByDefaultAndOtherFormatsRefuseIt) {
  namespace fs = std::filesystem;
  const fs::path dir = testing::MakeScratchDir("7s_colour");
  const ColourCamera colour = SevenScenesKinectColourCamera();
  ASSERT_TRUE(cv::imwrite((dir / "frame-000000.depth.png").string(),
                          cv::Mat(480, 640, CV_16UC1, cv::Scalar(kPlaneZ * 1000))));
  cv::Mat bgr;
  cv::cvtColor(RenderColour(colour), bgr, cv::COLOR_RGB2BGR);
  ASSERT_TRUE(cv::imwrite((dir / "frame-000000.color.png").string(), bgr));
  std::ofstream(dir / "camera-intrinsics.txt") << "585 0 320\n0 585 240\n0 0 1\n";

  auto by_default = OpenSource("7scenes:" + dir.string());
  ASSERT_TRUE(by_default.ok()) << by_default.status();
  auto f = (*by_default)->ReadFrame(0);
  ASSERT_TRUE(f.ok()) << f.status();
  EXPECT_LE(WorstError(f->rgb, DepthCamera()), 1);

  auto as_stored = OpenSource("7scenes:" + dir.string() + "?colour=registered");
  ASSERT_TRUE(as_stored.ok()) << as_stored.status();
  auto g = (*as_stored)->ReadFrame(0);
  ASSERT_TRUE(g.ok()) << g.status();
  EXPECT_GT(WorstError(g->rgb, DepthCamera()), 10);

  auto icl = OpenSource("icl:" + dir.string() + "?colour=kinect1");
  ASSERT_FALSE(icl.ok());
  EXPECT_NE(icl.status().message().find("colour=kinect1"), std::string::npos) << icl.status();
  auto bad = OpenSource("7scenes:" + dir.string() + "?colour=bgr");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("'bgr'"), std::string::npos) << bad.status();
}

}  // namespace
}  // namespace fr
