// The structured-light noise model on surfaces whose exact depth is known: its spread follows
// the axial model plus the disparity steps, its values lie on the disparity lattice, it drops
// grazing surfaces, discontinuities and the too near, and it is the same for the same frame.
#include "remote_server/sources/depth_noise.h"

#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "remote_server/sources/source_factory.h"
#include "tests/support/test_support.h"

namespace fr {
namespace {

CameraIntrinsics Kinect() {
  CameraIntrinsics k;
  k.width = 640, k.height = 480, k.fx = k.fy = 525, k.cx = 319.5, k.cy = 239.5;
  return k;
}

TEST(DepthNoiseTest, AFlatWallSpreadsAsTheAxialModelAndTheDisparityStepsSay) {
  const CameraIntrinsics k = Kinect();
  const DepthNoiseOptions o;
  for (const double z : {1.0, 2.0, 3.5}) {
    const cv::Mat exact(480, 640, CV_32FC1, cv::Scalar(z));
    const cv::Mat noisy = ApplyStructuredLightNoise(exact, k, o, 1, 0);
    double sum = 0, sum2 = 0, off_lattice = 0;
    int n = 0;
    for (int v = 1; v + 1 < 480; ++v) {
      for (int u = 1; u + 1 < 640; ++u) {
        const double d = noisy.at<float>(v, u);
        ASSERT_GT(d, 0.0) << "a fronto-parallel wall inside the range loses no pixel";
        sum += d, sum2 += d * d, ++n;
        const double steps = k.fx * o.baseline_m / d * o.disparity_steps_px;
        off_lattice = std::max(off_lattice, std::abs(steps - std::round(steps)));
      }
    }
    const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
    const double sigma_z = 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4);
    const double step = z * z / (k.fx * o.baseline_m * o.disparity_steps_px);
    // Nguyen's σ_z is the total spread (quantisation included) unless the steps alone exceed it.
    const double expected = std::max(sigma_z, step / std::sqrt(12.0));
    EXPECT_NEAR(sd, expected, 0.2 * expected) << "z = " << z;
    EXPECT_NEAR(mean, z, 0.3 * step + 3 * sd / std::sqrt(n)) << "z = " << z;
    EXPECT_LT(off_lattice, 1e-3) << "every depth is a whole number of 1/8-pixel disparities";
  }
}

TEST(DepthNoiseTest, GrazingSurfacesDiscontinuitiesAndTheTooNearHaveNoDepth) {
  const CameraIntrinsics k = Kinect();
  // Left half: a plane whose normal is 89° from the optical axis (a floor seen from its own
  // height; rays near its vanishing line meet it at more than 80°, here u in 232..288); right
  // half: a wall at 2 m with a box at 1 m in its middle; the top rows at 0.3 m.
  cv::Mat exact(480, 640, CV_32FC1, cv::Scalar(2.0));
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 320; ++u) {
      // z = c / (x sin a + cos a) on the plane n = (sin a, 0, cos a), through z = 2 at u = 230.
      const double a = 89.0 * M_PI / 180.0;
      const double x = (u - k.cx) / k.fx, x0 = (230 - k.cx) / k.fx;
      const double z = 2.0 * (x0 * std::sin(a) + std::cos(a)) / (x * std::sin(a) + std::cos(a));
      exact.at<float>(v, u) = z > 0 && z < 20 ? static_cast<float>(z) : 0.0f;
    }
  }
  exact(cv::Rect(440, 200, 80, 80)).setTo(1.0);
  exact(cv::Rect(320, 0, 320, 40)).setTo(0.3);
  const cv::Mat noisy = ApplyStructuredLightNoise(exact, k, DepthNoiseOptions{}, 7, 3);
  int grazing_valid = 0;
  for (int v = 60; v < 420; ++v)
    for (int u = 232; u < 288; ++u) grazing_valid += noisy.at<float>(v, u) > 0;
  EXPECT_LT(grazing_valid, 56 * 360 / 100) << "beyond the grazing limit: (almost) no depth";
  // Where the same plane is seen at under 75° (u < 190) most pixels keep their depth.
  EXPECT_GT(cv::countNonZero(noisy(cv::Rect(20, 60, 160, 360)) > 0), 160 * 360 * 9 / 10);
  // The wall pixels beside the box's edge (the far side) are gone, the box's own are kept.
  int far_side = 0, near_side = 0;
  for (int v = 210; v < 270; ++v) {
    far_side += noisy.at<float>(v, 439) > 0;
    near_side += noisy.at<float>(v, 441) > 0;
  }
  EXPECT_EQ(far_side, 0);
  EXPECT_GE(near_side, 50);
  EXPECT_EQ(cv::countNonZero(noisy(cv::Rect(330, 5, 300, 30))), 0) << "0.3 m is under the range";
  // The middle of the wall keeps its depth.
  EXPECT_GT(cv::countNonZero(noisy(cv::Rect(340, 300, 280, 150))), 280 * 150 * 99 / 100);
}

TEST(DepthNoiseTest, TheSameFrameGetsTheSameNoiseAndAnotherFrameOther) {
  const CameraIntrinsics k = Kinect();
  const cv::Mat exact(480, 640, CV_32FC1, cv::Scalar(2.5));
  const cv::Mat a = ApplyStructuredLightNoise(exact, k, DepthNoiseOptions{}, 1, 5);
  const cv::Mat b = ApplyStructuredLightNoise(exact, k, DepthNoiseOptions{}, 1, 5);
  const cv::Mat c = ApplyStructuredLightNoise(exact, k, DepthNoiseOptions{}, 1, 6);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a, c, cv::NORM_L1), 0.0);
}

// Each pixel draws its own numbers: any split of the rows (threads) gives the same capture.
TEST(DepthNoiseTest, RowsMadeSeparatelyAreTheWholeCapture) {
  const CameraIntrinsics k = Kinect();
  cv::Mat exact(480, 640, CV_32FC1, cv::Scalar(2.5));
  exact(cv::Rect(200, 100, 160, 200)).setTo(1.2);  // edges and lateral draws across the splits
  const cv::Mat whole = ApplyStructuredLightNoise(exact, k, DepthNoiseOptions{}, 3, 9);
  cv::Mat pieces(exact.size(), CV_32FC1, cv::Scalar(-1));
  for (const auto& [begin, end] : {std::pair{0, 101}, {101, 102}, {102, 480}})
    ApplyStructuredLightNoiseToRows(exact, k, DepthNoiseOptions{}, 3, 9, begin, end, &pieces);
  EXPECT_EQ(cv::norm(whole, pieces, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::countNonZero(whole), 640 * 480 * 9 / 10);
}

TEST(DepthNoiseTest, TheSyntheticSourceTakesNoiseAndSpeedFromItsUri) {
  auto exact = OpenSource("synthetic?width=160&height=120");
  auto noisy = OpenSource("synthetic?width=160&height=120&noise=kinect");
  auto fast = OpenSource("synthetic?width=160&height=120&speed=2");
  ASSERT_TRUE(exact.ok() && noisy.ok() && fast.ok());
  auto a = (*exact)->ReadFrame(20);
  auto b = (*noisy)->ReadFrame(20);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_GT(cv::norm(a->depth_m, b->depth_m, cv::NORM_L1), 0.0);
  const double valid = ComputeDepthStats(b->depth_m).valid_fraction();
  EXPECT_GT(valid, 0.8);
  EXPECT_LT(valid, ComputeDepthStats(a->depth_m).valid_fraction());
  EXPECT_EQ(cv::norm(a->rgb, b->rgb, cv::NORM_INF), 0.0) << "the noise is depth only";
  auto f = (*fast)->ReadFrame(10);
  ASSERT_TRUE(f.ok());
  EXPECT_LT((f->T_world_camera->matrix() - a->T_world_camera->matrix()).norm(), 1e-9)
      << "speed 2: frame 10 is where frame 20 is at speed 1";
  EXPECT_EQ(f->timestamp_us, (*exact)->ReadFrame(10)->timestamp_us);
  for (const char* bad : {"synthetic?noise=foo", "synthetic?speed=0", "synthetic?speed=11"}) {
    auto s = OpenSource(bad);
    ASSERT_FALSE(s.ok()) << bad;
    EXPECT_NE(s.status().message().find(
                  std::string(bad).find("noise") != std::string::npos ? "noise" : "speed"),
              std::string::npos)
        << s.status();
  }
}

// `hfov` sets the focal length for the image's width: 87° (a RealSense D435's depth camera) at
// 640 px is f = 320 / tan(43.5°) = 337.2 px; the view widens around the same centre ray.
TEST(DepthNoiseTest, TheSyntheticSourceTakesItsFieldOfViewFromItsUri) {
  auto wide = OpenSource("synthetic?hfov=87");
  auto standard = OpenSource("synthetic");
  ASSERT_TRUE(wide.ok() && standard.ok());
  EXPECT_NEAR((*wide)->info().intrinsics.fx, 320.0 / std::tan(43.5 * M_PI / 180.0), 1e-9);
  EXPECT_EQ((*wide)->info().intrinsics.fx, (*wide)->info().intrinsics.fy);
  EXPECT_EQ((*standard)->info().intrinsics.fx, 525.0);
  auto a = (*wide)->ReadFrame(5);
  auto b = (*standard)->ReadFrame(5);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->intrinsics.fx, (*wide)->info().intrinsics.fx);
  // The four pixels around the principal point (319.5, 239.5) sit symmetrically about the same
  // centre ray: their mean depth is the same surface point's, to second order.
  auto centre = [](const cv::Mat& d) { return cv::mean(d(cv::Rect(319, 239, 2, 2)))[0]; };
  EXPECT_NEAR(centre(a->depth_m), centre(b->depth_m), 1e-3);
  for (const char* bad : {"synthetic?hfov=10", "synthetic?hfov=121", "synthetic?hfov=-5"}) {
    auto s = OpenSource(bad);
    ASSERT_FALSE(s.ok()) << bad;
    EXPECT_NE(s.status().message().find("hfov"), std::string::npos) << s.status();
  }
}

// A recorded source's clean depth (a render's, as ICL-NUIM's) read through the same model with
// ?noise=kinect: each frame is the model applied to the stored depth with the source's seed and
// the frame's index; colour and poses stay as stored.
TEST(DepthNoiseTest, ARecordedSourceIsReadThroughTheModelWithNoiseKinect) {
  const std::string dir = testing::MakeScratchDir("noisy_open3d");
  namespace fs = std::filesystem;
  fs::create_directories(fs::path(dir) / "color");
  fs::create_directories(fs::path(dir) / "depth");
  std::string log;
  for (int i = 0; i < 2; ++i) {
    cv::Mat depth(480, 640, CV_16UC1, cv::Scalar(2000 + 100 * i));
    depth(cv::Rect(200, 150, 200, 150)).setTo(1200);  // a box before the wall: edges
    ASSERT_TRUE(cv::imwrite(dir + "/depth/" + std::to_string(i) + ".png", depth));
    ASSERT_TRUE(cv::imwrite(dir + "/color/" + std::to_string(i) + ".png",
                            cv::Mat(480, 640, CV_8UC3, cv::Scalar(30, 60, 90 + i))));
    log += std::to_string(i) + " " + std::to_string(i) + " 2\n1 0 0 " + std::to_string(0.1 * i) +
           "\n0 1 0 0\n0 0 1 0\n0 0 0 1\n";
  }
  std::ofstream(fs::path(dir) / "trajectory.log") << log;
  auto clean = OpenSource("open3d:" + dir);
  auto noisy = OpenSource("open3d:" + dir + "?noise=kinect");
  auto other_seed = OpenSource("open3d:" + dir + "?noise=kinect&seed=7");
  ASSERT_TRUE(clean.ok() && noisy.ok() && other_seed.ok()) << noisy.status();
  EXPECT_EQ((*noisy)->info().frame_count, 2);
  EXPECT_TRUE((*noisy)->info().has_ground_truth);
  for (int i = 0; i < 2; ++i) {
    auto a = (*clean)->ReadFrame(i);
    auto b = (*noisy)->ReadFrame(i);
    auto c = (*other_seed)->ReadFrame(i);
    ASSERT_TRUE(a.ok() && b.ok() && c.ok());
    const cv::Mat expected =
        ApplyStructuredLightNoise(a->depth_m, a->intrinsics, DepthNoiseOptions{}, 1, i);
    EXPECT_EQ(cv::norm(b->depth_m, expected, cv::NORM_INF), 0.0) << "frame " << i;
    EXPECT_GT(cv::norm(a->depth_m, b->depth_m, cv::NORM_L1), 0.0);
    EXPECT_GT(cv::norm(b->depth_m, c->depth_m, cv::NORM_L1), 0.0) << "another seed, other noise";
    const double valid = ComputeDepthStats(b->depth_m).valid_fraction();
    EXPECT_GT(valid, 0.9);
    EXPECT_LT(valid, 1.0) << "the box's edges lose their depth";
    EXPECT_EQ(cv::norm(a->rgb, b->rgb, cv::NORM_INF), 0.0) << "the noise is depth only";
    ASSERT_TRUE(b->T_world_camera.has_value());
    EXPECT_NEAR(b->T_world_camera->translation().x(), 0.1 * i, 1e-9);
  }
  auto live = OpenSource("openni2?noise=kinect");
  ASSERT_FALSE(live.ok());
  EXPECT_NE(live.status().message().find("not a live camera"), std::string::npos) << live.status();
}

}  // namespace
}  // namespace fr
