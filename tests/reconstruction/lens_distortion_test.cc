// The lens model and the frame undistorter: raw clouds (per-ray undistortion) and the map's
// pinhole pyramid (resampled frames) see the same geometry.
#include "remote_server/sources/lens_distortion.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "remote_server/reconstruction/frame_pyramid.h"
#include "remote_server/sources/back_projection.h"

namespace fr {
namespace {

// TUM fr1's calibration (strong k2) on a quarter-size image.
CameraIntrinsics Fr1Quarter() {
  CameraIntrinsics k;
  k.width = 160;
  k.height = 120;
  k.fx = 517.3 / 4, k.fy = 516.5 / 4, k.cx = 318.6 / 4, k.cy = 255.3 / 4;
  k.k1 = 0.2624, k.k2 = -0.9531, k.p1 = -0.0054, k.p2 = 0.0026;
  return k;
}

// A tilted plane Z = 2 + 0.3 X + 0.2 Y: the depth along the ideal ray (x, y).
double PlaneDepth(const Eigen::Vector2d& x) { return 2.0 / (1.0 - 0.3 * x.x() - 0.2 * x.y()); }

// What the distorted camera records of the plane: at each pixel, the depth along the ray the
// lens images there.
RgbdFrame DistortedPlane(const CameraIntrinsics& k) {
  RgbdFrame f;
  f.intrinsics = k;
  f.depth_m = cv::Mat(k.height, k.width, CV_32FC1);
  f.rgb = cv::Mat(k.height, k.width, CV_8UC3, cv::Scalar(100, 150, 200));
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      const auto ray =
          UndistortNormalised(k, Eigen::Vector2d((u - k.cx) / k.fx, (v - k.cy) / k.fy));
      // Pixels that no ray reaches (beyond the model's fold) record nothing.
      f.depth_m.at<float>(v, u) = ray ? static_cast<float>(PlaneDepth(*ray)) : 0.0f;
    }
  }
  return f;
}

TEST(LensDistortionTest, UndistortInvertsDistortInsideTheOneToOneRegion) {
  const CameraIntrinsics k = Fr1Quarter();
  const double max_r2 = MaxValidRadius2(k);
  EXPECT_NEAR(max_r2, 0.548, 0.002);  // 1 + 3 k1 s + 5 k2 s^2 = 0
  double worst = 0;
  int inside = 0, refused = 0;
  for (int v = 0; v < k.height; v += 3) {
    for (int u = 0; u < k.width; u += 3) {
      const Eigen::Vector2d x((u - k.cx) / k.fx, (v - k.cy) / k.fy);
      if (x.squaredNorm() < 0.98 * max_r2) {
        ++inside;
        const auto back = UndistortNormalised(k, DistortNormalised(k, x));
        ASSERT_TRUE(back.has_value()) << u << "," << v;
        worst = std::max(worst, (*back - x).norm());
      }
      // A distorted coordinate beyond the fold's image has no ray.
      const Eigen::Vector2d far = x * 1.6;
      if (far.norm() > 1.05 * std::sqrt(max_r2) * (1 + k.k1 * max_r2 + k.k2 * max_r2 * max_r2))
        refused += !UndistortNormalised(k, far).has_value();
    }
  }
  EXPECT_GT(inside, 1000);
  EXPECT_LT(worst * k.fx, 1e-6) << "pixels";
  EXPECT_GT(refused, 0);
  // Without a fold there is no bound.
  CameraIntrinsics mild = k;
  mild.k2 = 0.1;
  EXPECT_TRUE(std::isinf(MaxValidRadius2(mild)));
}

// Per pixel of the pinhole grid: the resampled depth against the plane's depth along that
// pixel's ray; and the same comparison for the distorted frame taken as pinhole (what the map's
// pyramid did before), which is far off towards the borders.
TEST(LensDistortionTest, ResampledFrameIsThePinholeImageOfTheScene) {
  const CameraIntrinsics k = Fr1Quarter();
  const RgbdFrame distorted = DistortedPlane(k);
  const cv::Mat before = distorted.depth_m.clone();
  LensUndistorter undistorter;
  const RgbdFrame pinhole = undistorter.Apply(distorted);
  EXPECT_FALSE(pinhole.intrinsics.HasDistortion());
  EXPECT_EQ(cv::norm(before, distorted.depth_m, cv::NORM_INF), 0.0) << "the input is left alone";
  ASSERT_EQ(pinhole.depth_m.size(), distorted.depth_m.size());
  ASSERT_EQ(pinhole.rgb.size(), distorted.rgb.size());
  int valid = 0, close = 0, near = 0;
  double worst_as_pinhole = 0;
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      const double truth = PlaneDepth(Eigen::Vector2d((u - k.cx) / k.fx, (v - k.cy) / k.fy));
      if (distorted.depth_m.at<float>(v, u) > 0) {
        worst_as_pinhole =
            std::max(worst_as_pinhole, std::abs(distorted.depth_m.at<float>(v, u) - truth));
      }
      const float d = pinhole.depth_m.at<float>(v, u);
      if (d <= 0) continue;  // imaged outside the sensor
      ++valid;
      // Nearest-neighbour resampling: off by up to half a source pixel along the plane's
      // gradient (~8 mm per pixel at this quarter resolution), more where the lens compresses
      // the image near its fold.
      close += std::abs(d - truth) < 0.01;
      near += std::abs(d - truth) < 0.03;
    }
  }
  EXPECT_GT(valid, k.width * k.height * 8 / 10);
  EXPECT_GT(close, valid * 99 / 100);
  EXPECT_GE(near, valid - valid / 1000);
  EXPECT_GT(worst_as_pinhole, 0.03) << "the test scene must be distorted measurably";
  // Undistorting a frame that has no distortion is the frame itself.
  const RgbdFrame again = undistorter.Apply(pinhole);
  EXPECT_EQ(again.depth_m.data, pinhole.depth_m.data);
}

// The map's pyramid of the resampled frame and the raw cloud of the distorted frame are points
// of the same surface: both lie on the plane; the pyramid of the distorted frame taken as
// pinhole (what map mode did before) does not.
TEST(LensDistortionTest, MapPyramidAndRawCloudLieOnTheScene) {
  const CameraIntrinsics k = Fr1Quarter();
  const RgbdFrame distorted = DistortedPlane(k);
  // Distance of a point from the plane Z = 2 + 0.3 X + 0.2 Y.
  auto off_plane = [](float x, float y, float z) {
    return std::abs(z - 2.0 - 0.3 * x - 0.2 * y) / std::sqrt(1 + 0.09 + 0.04);
  };
  auto p95 = [](std::vector<double> d) {
    EXPECT_GT(d.size(), 1000u);
    std::sort(d.begin(), d.end());
    return d.empty() ? 0.0 : d[d.size() * 95 / 100];
  };
  PointCloud raw;
  BackProjectionOptions bo;
  bo.world_frame = false;
  BackProjector(k).Project(distorted, bo, &raw);
  ASSERT_GT(raw.size(), static_cast<std::size_t>(k.width * k.height * 8 / 10));
  std::vector<double> raw_off;
  for (const auto& p : raw.positions) raw_off.push_back(off_plane(p.x(), p.y(), p.z()));
  EXPECT_LT(p95(raw_off), 1e-4) << "raw cloud, m";
  recon::FramePyramidOptions po;
  po.levels = 1;
  po.bilateral_sigma_depth_m = 0.0f;
  auto pyramid_p95 = [&](const RgbdFrame& f, const CameraIntrinsics& kk) {
    const recon::FramePyramid pyramid = recon::BuildFramePyramid(f.depth_m, f.rgb, kk, po);
    std::vector<double> off;
    const cv::Mat& vertex = pyramid.levels[0].vertex;
    for (int v = 0; v < vertex.rows; ++v) {
      for (int u = 0; u < vertex.cols; ++u) {
        const cv::Vec3f p = vertex.at<cv::Vec3f>(v, u);
        if (p[2] > 0) off.push_back(off_plane(p[0], p[1], p[2]));
      }
    }
    return p95(off);
  };
  LensUndistorter undistorter;
  const RgbdFrame pinhole = undistorter.Apply(distorted);
  const double with = pyramid_p95(pinhole, pinhole.intrinsics);
  CameraIntrinsics as_pinhole = k;
  as_pinhole.k1 = as_pinhole.k2 = as_pinhole.p1 = as_pinhole.p2 = 0;
  const double without = pyramid_p95(distorted, as_pinhole);
  std::printf("p95 distance from the plane: %.2f mm undistorted, %.2f mm as pinhole\n", with * 1e3,
              without * 1e3);
  // Nearest-neighbour resampling: half a pixel of the plane's depth gradient (~4 mm).
  EXPECT_LT(with, 0.006);
  EXPECT_GT(without, 3 * with) << "ignoring the distortion is visible";
}

}  // namespace
}  // namespace fr
