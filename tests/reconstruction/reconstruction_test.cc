// Surfel fusion and tracking on the synthetic scene (exact ground truth) and, when present, on
// the real datasets.
#include <cmath>
#include <utility>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "foveation/metrics.h"
#include "remote_server/reconstruction/frame_pyramid.h"
#include "remote_server/reconstruction/reconstruction_run.h"
#include "remote_server/reconstruction/surfel_fusion.h"
#include "remote_server/reconstruction/surfel_map.h"
#include "remote_server/reconstruction/trajectory_metrics.h"
#include "remote_server/sources/back_projection.h"
#include "remote_server/sources/depth_noise.h"
#include "remote_server/sources/source_factory.h"
#include "tests/support/test_support.h"

namespace fr::recon {
namespace {

RgbdFrame SyntheticFrame(std::int64_t index, const char* uri = "synthetic:room-static") {
  auto source = testing::ValueOrDie(OpenSource(uri), uri);
  return testing::ValueOrDie(source->ReadFrame(index), uri);
}

// A textured plane z = distance in front of a camera at `T_wc` (world plane fixed by the first
// call).
RgbdFrame PlaneFrame(const Eigen::Isometry3d& T_wc, const Eigen::Vector4d& plane_world) {
  RgbdFrame f;
  f.intrinsics = CameraIntrinsics{};
  f.depth_m = cv::Mat(480, 640, CV_32FC1, cv::Scalar(0));
  f.rgb = cv::Mat(480, 640, CV_8UC3, cv::Scalar(128, 128, 128));
  const Eigen::Vector3d n = plane_world.head<3>();
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      const Eigen::Vector3d ray_c((u - 319.5) / 525.0, (v - 239.5) / 525.0, 1.0);
      const Eigen::Vector3d o = T_wc.translation(), d = T_wc.linear() * ray_c;
      const double t = -(n.dot(o) + plane_world[3]) / n.dot(d);  // world distance along d (z = t)
      if (t > 0) f.depth_m.at<float>(v, u) = static_cast<float>(t);
    }
  }
  f.T_world_camera = T_wc;
  return f;
}

TEST(FramePyramidTest, VerticesAndNormalsOfAPlane) {
  const RgbdFrame f = PlaneFrame(Eigen::Isometry3d::Identity(), Eigen::Vector4d(0, 0, 1, -2));
  const FramePyramid p = BuildFramePyramid(f.depth_m, f.rgb, f.intrinsics);
  ASSERT_EQ(p.levels.size(), 4u);
  EXPECT_EQ(p.levels[2].vertex.cols, 160);
  EXPECT_EQ(p.levels[3].vertex.cols, 80);
  for (const auto& l : p.levels) {
    const cv::Vec3f v = l.vertex.at<cv::Vec3f>(l.vertex.rows / 2, l.vertex.cols / 2);
    const cv::Vec3f n = l.normal.at<cv::Vec3f>(l.vertex.rows / 2, l.vertex.cols / 2);
    EXPECT_NEAR(v[2], 2.0f, 1e-5);
    EXPECT_NEAR(n[2], -1.0f, 1e-4);  // facing the camera
    // Back-projection with the level's intrinsics lands on the same plane everywhere.
    const cv::Vec3f corner = l.vertex.at<cv::Vec3f>(3, 3);
    EXPECT_NEAR(corner[2], 2.0f, 1e-5);
  }
}

// A coarser level only while it stays min_level_width_px wide: a 320x240 frame stops at 80x60.
TEST(FramePyramidTest, ItStopsHalvingAtTheNarrowestLevelItKeeps) {
  const RgbdFrame f = PlaneFrame(Eigen::Isometry3d::Identity(), Eigen::Vector4d(0, 0, 1, -2));
  cv::Mat depth, rgb;
  cv::resize(f.depth_m, depth, cv::Size(320, 240), 0, 0, cv::INTER_NEAREST);
  cv::resize(f.rgb, rgb, cv::Size(320, 240), 0, 0, cv::INTER_NEAREST);
  const FramePyramid p = BuildFramePyramid(depth, rgb, HalveIntrinsics(f.intrinsics));
  ASSERT_EQ(p.levels.size(), 3u);
  EXPECT_EQ(p.levels[2].vertex.cols, 80);
  FramePyramidOptions o;
  o.min_level_width_px = 20;
  EXPECT_EQ(BuildFramePyramid(depth, rgb, HalveIntrinsics(f.intrinsics), o).levels.size(), 4u);
  o.min_level_width_px = 0;
  EXPECT_FALSE(o.Validate().ok());
}

// The bilateral pre-filter on a noisy wall at 2 m with a box 1 m in front: the normals it
// leaves are closer to the wall's, and the box's edge stays a step (no depth in between).
TEST(FramePyramidTest, TheBilateralFilterSmoothsNoiseAndKeepsDepthEdges) {
  CameraIntrinsics k;
  k.width = 640, k.height = 480, k.fx = k.fy = 525, k.cx = 319.5, k.cy = 239.5;
  cv::Mat exact(480, 640, CV_32FC1, cv::Scalar(2.0));
  exact(cv::Rect(400, 100, 200, 280)).setTo(1.0);
  const cv::Mat noisy = ApplyStructuredLightNoise(exact, k, DepthNoiseOptions{}, 3, 0);
  FramePyramidOptions raw_options;
  raw_options.bilateral_sigma_depth_m = 0.0f;
  const FramePyramid raw = BuildFramePyramid(noisy, cv::Mat(), k, raw_options);
  const FramePyramid smooth = BuildFramePyramid(noisy, cv::Mat(), k);  // the default filters
  ASSERT_GT(FramePyramidOptions().bilateral_sigma_depth_m, 0.0f);
  auto mean_normal_error_deg = [](const PyramidLevel& l) {
    double sum = 0;
    int n = 0;
    for (int v = 20; v < 460; ++v) {
      for (int u = 20; u < 380; ++u) {  // the wall, away from the box
        const cv::Vec3f nn = l.normal.at<cv::Vec3f>(v, u);
        if (nn[2] == 0.0f) continue;
        sum += std::acos(std::min(1.0f, std::abs(nn[2]))) * 180.0 / M_PI, ++n;
      }
    }
    return n > 0 ? sum / n : 180.0;
  };
  const double raw_error = mean_normal_error_deg(raw.levels[0]);
  const double smooth_error = mean_normal_error_deg(smooth.levels[0]);
  EXPECT_LT(smooth_error, 0.5 * raw_error) << raw_error << " deg unfiltered";
  int between = 0, valid = 0;
  for (int v = 100; v < 380; ++v) {
    for (int u = 380; u < 420; ++u) {  // across the box's left edge
      const float z = smooth.levels[0].vertex.at<cv::Vec3f>(v, u)[2];
      if (z <= 0.0f) continue;
      ++valid;
      between += z > 1.15f && z < 1.8f;
    }
  }
  EXPECT_GT(valid, 1000);
  EXPECT_EQ(between, 0) << "the filter blurred the depth step";
}

// Depth error (RMS, metres) and mean normal error (degrees) of a pyramid's finest level against
// the exact depth's, over the pixels both have a normal.
std::pair<double, double> LevelErrors(const PyramidLevel& a, const PyramidLevel& exact) {
  double dz2 = 0, angle = 0;
  int n = 0;
  for (int v = 0; v < a.normal.rows; ++v) {
    for (int u = 0; u < a.normal.cols; ++u) {
      const cv::Vec3f x = a.normal.at<cv::Vec3f>(v, u), y = exact.normal.at<cv::Vec3f>(v, u);
      if (x[2] == 0.0f || y[2] == 0.0f) continue;
      angle += std::acos(std::min(1.0f, x.dot(y))) * 180.0 / M_PI;
      dz2 += std::pow(a.vertex.at<cv::Vec3f>(v, u)[2] - exact.vertex.at<cv::Vec3f>(v, u)[2], 2);
      ++n;
    }
  }
  EXPECT_GT(n, 10000) << "too few normals";
  return {n > 0 ? std::sqrt(dz2 / n) : 1e9, n > 0 ? angle / n : 180.0};
}

// A disparity sensor's noise and steps grow as z² / f (5.7-9.7 cm at 3-4 m for a 320x240
// Kinect-class frame, f = 262.5 px): a range σ held at every depth leaves them, the filter on
// inverse depth (the default) averages them, at both sizes of the noisy room. Near the camera
// it smooths less: a 2 cm step at 0.7 m stays a step, which the fixed σ blurred.
TEST(FramePyramidTest, TheBilateralFilterFollowsTheDisparitySteps) {
  ASSERT_TRUE(FramePyramidOptions().bilateral_range_follows_disparity);
  FramePyramidOptions fixed_options;
  fixed_options.bilateral_range_follows_disparity = false;
  FramePyramidOptions unfiltered;
  unfiltered.bilateral_sigma_depth_m = 0.0f;
  for (const std::string size : {"&width=320&height=240", "&width=640&height=480"}) {
    for (const int frame : {120, 236}) {
      const RgbdFrame noisy =
          SyntheticFrame(frame, ("synthetic:room-static?noise=kinect" + size).c_str());
      const RgbdFrame exact =
          SyntheticFrame(frame, ("synthetic:room-static?noise=none" + size).c_str());
      const FramePyramid reference =
          BuildFramePyramid(exact.depth_m, cv::Mat(), exact.intrinsics, unfiltered);
      auto errors = [&](const FramePyramidOptions& o) {
        return LevelErrors(
            BuildFramePyramid(noisy.depth_m, cv::Mat(), noisy.intrinsics, o).levels[0],
            reference.levels[0]);
      };
      const auto [fixed_rms, fixed_angle] = errors(fixed_options);
      const auto [rms, angle] = errors(FramePyramidOptions{});
      EXPECT_LT(rms, 0.9 * fixed_rms) << size << " frame " << frame;
      EXPECT_LT(angle, fixed_angle) << size << " frame " << frame;
    }
  }

  CameraIntrinsics k;
  k.width = 320, k.height = 240, k.fx = k.fy = 262.5, k.cx = 159.5, k.cy = 119.5;
  cv::Mat near(240, 320, CV_32FC1, cv::Scalar(0.70));
  near(cv::Rect(160, 0, 160, 240)).setTo(0.68);
  auto blurred = [&](const FramePyramidOptions& o) {
    const FramePyramid p = BuildFramePyramid(near, cv::Mat(), k, o);
    int between = 0;
    for (int v = 10; v < 230; ++v) {
      for (int u = 150; u < 170; ++u) {
        const float z = p.levels[0].vertex.at<cv::Vec3f>(v, u)[2];
        between += z > 0.685f && z < 0.695f;
      }
    }
    return between;
  };
  EXPECT_GT(blurred(fixed_options), 200) << "the fixed sigma did not blur: the case shows nothing";
  EXPECT_EQ(blurred(FramePyramidOptions{}), 0) << "the step at 0.7 m was blurred";
}

TEST(SurfelMapTest, FusingTheSameFrameTwiceKeepsTheCountAndRaisesConfidence) {
  const RgbdFrame f = SyntheticFrame(0);
  const FramePyramid p = BuildFramePyramid(f.depth_m, f.rgb, f.intrinsics);
  SurfelMap map;
  const Eigen::Isometry3f T = f.T_world_camera->cast<float>();
  map.Fuse(p.levels[0], f.rgb, T, 0);
  const std::size_t n = map.size();
  ASSERT_GT(n, 100000u);
  double c0 = 0;
  for (const auto& s : map.surfels()) c0 += s.confidence;
  const FuseStats st = map.Fuse(p.levels[0], f.rgb, T, 1);
  EXPECT_EQ(map.size(), n);
  EXPECT_EQ(st.added, 0u);
  EXPECT_EQ(st.fused, n);
  double c1 = 0;
  for (const auto& s : map.surfels()) c1 += s.confidence;
  EXPECT_NEAR(c1, 2 * c0, 1e-3 * c0);
}

TEST(SurfelMapTest, APlaneSeenFromTwoPosesFusesIntoOneLayer) {
  const Eigen::Vector4d plane(0, 0, 1, -2.5);  // z = 2.5 m in the world
  Eigen::Isometry3d a = Eigen::Isometry3d::Identity(), b = Eigen::Isometry3d::Identity();
  b.translation() = Eigen::Vector3d(0.07, -0.03, 0.1);
  b.linear() = Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitY()).toRotationMatrix();
  SurfelMap map;
  for (int i = 0; i < 2; ++i) {
    const RgbdFrame f = PlaneFrame(i == 0 ? a : b, plane);
    const FramePyramid p = BuildFramePyramid(f.depth_m, f.rgb, f.intrinsics);
    map.Fuse(p.levels[0], f.rgb, f.T_world_camera->cast<float>(), i);
    if (i == 0) {
      ASSERT_GT(map.size(), 250000u);
    }
  }
  // The second view overlaps the first almost entirely: a doubled layer would nearly double
  // the count; only the newly seen strip may add surfels.
  const std::size_t first = 640 * 480 - 2 * 640 - 2 * 478;  // pixels with a normal
  EXPECT_LT(map.size(), first * 13 / 10) << map.size();
  for (const auto& s : map.surfels()) ASSERT_NEAR(s.position.z(), 2.5f, 1e-3f);
}

TEST(SurfelMapTest, UnstableSurfelsAreRemovedAfterTheWindow) {
  SurfelMapOptions o;
  o.unstable_window = 5;
  SurfelMap map(o);
  const RgbdFrame f = SyntheticFrame(0);
  const FramePyramid p = BuildFramePyramid(f.depth_m, f.rgb, f.intrinsics);
  map.Fuse(p.levels[0], f.rgb, f.T_world_camera->cast<float>(), 0);
  ASSERT_GT(map.size(), 0u);
  EXPECT_EQ(map.stable_count(), 0u);
  // Frames without depth confirm nothing.
  PyramidLevel empty = p.levels[0];
  empty.vertex = cv::Mat(empty.vertex.size(), CV_32FC3, cv::Scalar::all(0));
  for (int t = 1; t <= 5; ++t) map.Fuse(empty, f.rgb, f.T_world_camera->cast<float>(), t);
  EXPECT_GT(map.size(), 0u) << "removed before the window ended";
  map.Fuse(empty, f.rgb, f.T_world_camera->cast<float>(), 6);
  EXPECT_EQ(map.size(), 0u);
}

TEST(SurfelMapTest, MemoryCapEvictsUnstableSurfelsFirst) {
  SurfelMapOptions o;
  o.max_surfels = 50000;
  SurfelMap map(o);
  const RgbdFrame f = SyntheticFrame(0);
  const FramePyramid p = BuildFramePyramid(f.depth_m, f.rgb, f.intrinsics);
  const FuseStats st = map.Fuse(p.levels[0], f.rgb, f.T_world_camera->cast<float>(), 0);
  EXPECT_EQ(map.size(), 50000u);
  EXPECT_GT(st.rejected_full, 0u);
}

TEST(SurfelFusionTest, GroundTruthMapOfTwoFramesMatchesTheBackProjectedClouds) {
  SurfelFusionOptions o;
  o.pose = PoseMode::kGroundTruth;
  SurfelFusion fusion(o);
  PointCloud clouds;
  for (int i = 0; i < 2; ++i) {
    const RgbdFrame f = SyntheticFrame(i * 5);
    ASSERT_TRUE(fusion.Process(f).ok());
    BackProjector projector(f.intrinsics);
    PointCloud c;
    BackProjectionOptions bo;
    bo.max_depth_m = o.pyramid.max_depth_m;
    projector.Project(f, bo, &c);
    clouds.positions.insert(clouds.positions.end(), c.positions.begin(), c.positions.end());
  }
  const PointCloud map = fusion.map().ExtractCloud(false);
  ASSERT_GT(map.size(), 100000u);
  // Every surfel lies on the measured surfaces: nearest back-projected point within 5 mm.
  foveation::PointKdTree index(clouds.positions);
  std::size_t far = 0;
  for (std::size_t i = 0; i < map.size(); i += 7) {
    std::uint32_t nearest = 0;
    float d2 = 0;
    ASSERT_TRUE(index.Nearest(map.positions[i], &nearest, &d2));
    if (d2 > 0.005f * 0.005f) ++far;
  }
  EXPECT_LT(far, map.size() / 7 / 100) << far;
}

TEST(SurfelFusionTest, GroundTruthModeReportsAFrameWithoutAPose) {
  SurfelFusionOptions o;
  o.pose = PoseMode::kGroundTruth;
  SurfelFusion fusion(o);
  RgbdFrame f = SyntheticFrame(0);
  f.T_world_camera.reset();
  const auto r = fusion.Process(f);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().ToString().find("ground-truth"), std::string::npos);
}

TEST(SurfelFusionTest, TrackingFromIdentityRecoversTheSyntheticTrajectory) {
  auto source = OpenSource("synthetic:room-static?frames=60");
  ASSERT_TRUE(source.ok());
  SurfelFusionOptions o;
  o.anchor_at_first_ground_truth = false;  // start at the identity
  SurfelFusion fusion(o);
  ReconstructionRunOptions ro;
  ro.fusion = o;
  auto run = RunReconstruction(source->get(), &fusion, ro);
  ASSERT_TRUE(run.ok()) << run.status().ToString();
  ASSERT_TRUE(run->error.has_value());
  EXPECT_EQ(run->lost, 0);
  // Frame-to-model tracking on exact data: measured 0.04 mm per frame of RPE and < 1 mm ATE; the
  // bound is loose against noise but fails on drift (before orthonormalising the chained poses,
  // tracking was lost by frame 16).
  EXPECT_LT(run->error->ate_rmse_m, 0.005) << "ATE " << run->error->ate_rmse_m;
}

// With the OpenCV comparison the run also scores the two trackers against each other, aligned as
// an ATE is. Through the source's poses g, with T_a, T_b the two optimal alignments, the alignment
// T_b^-1 T_a maps the estimate onto OpenCV's within |T_a a - g| + |g - T_b b| per frame, so by
// Minkowski's inequality the optimum between them is at most the sum of the two ATEs.
TEST(ReconstructionRunTest, TheComparisonScoresTheTwoTrackersAgainstEachOther) {
  auto source = OpenSource("synthetic:room?width=320&height=240&noise=kinect&frames=30");
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  ReconstructionRunOptions ro;
  ro.compare_opencv = true;
  SurfelFusion fusion(ro.fusion);
  auto run = RunReconstruction(source->get(), &fusion, ro);
  ASSERT_TRUE(run.ok()) << run.status().ToString();
  ASSERT_TRUE(run->error.has_value());
  ASSERT_TRUE(run->opencv_error.has_value());
  ASSERT_TRUE(run->versus_opencv.has_value());
  EXPECT_EQ(run->versus_opencv->poses, run->frames.size());
  EXPECT_TRUE(std::isfinite(run->versus_opencv->ate_rmse_m));
  EXPECT_GT(run->versus_opencv->ate_rmse_m, 0.0) << "two different trackers agree exactly?";
  EXPECT_LE(run->versus_opencv->ate_rmse_m,
            run->error->ate_rmse_m + run->opencv_error->ate_rmse_m + 1e-9);
  // Without the comparison there is nothing to compare with.
  ReconstructionRunOptions alone;
  SurfelFusion fusion_alone(alone.fusion);
  auto source_alone = OpenSource("synthetic:room?width=320&height=240&noise=kinect&frames=5");
  ASSERT_TRUE(source_alone.ok());
  auto run_alone = RunReconstruction(source_alone->get(), &fusion_alone, alone);
  ASSERT_TRUE(run_alone.ok()) << run_alone.status().ToString();
  EXPECT_FALSE(run_alone->versus_opencv.has_value());
}

// A camera moving ten times the room's speed (about 8 cm and 2.9 degrees a frame, changing
// direction: the constant-velocity guess is centimetres off) with a Kinect-class sensor's noise.
// Measured (640x480, 60 frames): 0.43 cm ATE with the 80x60 fourth level and each level iterated
// to convergence; 4.6 cm with the fourth level at fixed counts (1/2/2/4), 10.1 cm with the three
// levels at 1/2/2 that were the default before both.
TEST(SurfelFusionTest, AFastCameraIsPulledInByTheCoarsestLevelAndConvergedIterations) {
  auto source = OpenSource("synthetic:room?noise=kinect&speed=10&frames=60");
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  ReconstructionRunOptions ro;
  ASSERT_EQ(ro.fusion.pyramid.levels, 4);
  SurfelFusion fusion(ro.fusion);
  auto run = RunReconstruction(source->get(), &fusion, ro);
  ASSERT_TRUE(run.ok()) << run.status().ToString();
  ASSERT_TRUE(run->error.has_value());
  EXPECT_EQ(run->lost, 0);
  EXPECT_LT(run->error->ate_rmse_m, 0.02) << "ATE " << run->error->ate_rmse_m;
}

// The synthetic room with its flying ball and a Kinect-class sensor's noise: the ball's trail of
// surfels, seen a few times each, is not yet the model, so the tracker aligns with the stable map
// only. Measured (320x240, 120 frames): 0.69 cm ATE; predicting every surfel, the ball drags the
// pose to 9.4 cm (19 cm at worst).
TEST(SurfelFusionTest, AMovingObjectDoesNotDragTheTracker) {
  auto source = OpenSource("synthetic:room?width=320&height=240&noise=kinect&frames=120");
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  ReconstructionRunOptions ro;
  ASSERT_TRUE(ro.fusion.predict_stable_only);
  SurfelFusion fusion(ro.fusion);
  auto run = RunReconstruction(source->get(), &fusion, ro);
  ASSERT_TRUE(run.ok()) << run.status().ToString();
  ASSERT_TRUE(run->error.has_value());
  EXPECT_EQ(run->lost, 0);
  EXPECT_LT(run->error->ate_rmse_m, 0.02) << "ATE " << run->error->ate_rmse_m;
  // The first frames have no stable map yet: they are tracked against every surfel.
  EXPECT_GT(run->predicted_all, 0);
  EXPECT_LT(run->predicted_all, 40);
}

// A 320x240 Kinect-class camera moving six times the room's speed: its disparity steps (2.5 cm
// at 2 m, 7.8 cm at 3.5 m) are wider than a 6 cm range σ held at every depth, and the tracker
// slid off the map (measured, 60 frames: 25.1 cm ATE, 126 cm at the worst); with the
// pre-filter's range following the disparity it tracks to 0.94 cm (3.5 cm at the worst).
TEST(SurfelFusionTest, ALowResolutionNoisyCameraIsTrackedWithThePreFilterInDisparity) {
  auto ate_m = [](bool range_follows_disparity) {
    auto source = OpenSource("synthetic:room?width=320&height=240&noise=kinect&speed=6&frames=60");
    EXPECT_TRUE(source.ok()) << source.status().ToString();
    if (!source.ok()) return 1e9;
    ReconstructionRunOptions ro;
    ro.fusion.pyramid.bilateral_range_follows_disparity = range_follows_disparity;
    SurfelFusion fusion(ro.fusion);
    auto run = RunReconstruction(source->get(), &fusion, ro);
    EXPECT_TRUE(run.ok()) << run.status().ToString();
    if (!run.ok() || !run->error.has_value()) return 1e9;
    EXPECT_TRUE(!range_follows_disparity || run->lost == 0) << run->lost << " frames lost";
    return run->error->ate_rmse_m;
  };
  ASSERT_TRUE(FramePyramidOptions().bilateral_range_follows_disparity);
  const double ate = ate_m(true);
  EXPECT_LT(ate, 0.02) << "ATE " << ate;
  const double fixed_ate = ate_m(false);
  EXPECT_GT(fixed_ate, 0.05) << "with a fixed range sigma the case shows nothing: " << fixed_ate;
}

// The map's projections, fusion and the tracker split their work into a fixed number of chunks
// and merge them in order, so the reconstruction does not depend on how many cores ran it: the
// same poses and the same map, bit for bit, with one worker frame by frame, and with two or three
// workers through RunReconstruction, which prepares the next frame on a second thread meanwhile.
TEST(SurfelFusionTest, TheReconstructionIsTheSameForAnyNumberOfWorkers) {
  constexpr const char* kUri = "synthetic:room?width=320&height=240&noise=kinect&frames=25";
  struct Result {
    std::vector<Eigen::Matrix4f> poses;
    std::vector<Surfel> surfels;
  };
  Result one;
  {
    auto source = testing::ValueOrDie(OpenSource(kUri), kUri);
    ParallelExecutor pool(1);
    SurfelFusion fusion({}, &pool);
    for (std::int64_t i = 0; i < 25; ++i) {
      const RgbdFrame frame = testing::ValueOrDie(source->ReadFrame(i), "frame");
      const FusionFrameResult f = testing::ValueOrDie(fusion.Process(frame), "process");
      one.poses.push_back(f.T_world_camera.matrix());
    }
    one.surfels = fusion.map().surfels();
  }
  ASSERT_GT(one.surfels.size(), 1000u);
  for (std::size_t workers : {2u, 3u}) {
    auto source = testing::ValueOrDie(OpenSource(kUri), kUri);
    ParallelExecutor pool(workers);
    SurfelFusion fusion({}, &pool);
    const ReconstructionRun run =
        testing::ValueOrDie(RunReconstruction(source.get(), &fusion, {}), "run");
    ASSERT_EQ(run.estimate.size(), one.poses.size());
    for (std::size_t i = 0; i < one.poses.size(); ++i) {
      EXPECT_EQ(run.estimate[i].cast<float>().matrix(), one.poses[i])
          << "frame " << i << ", " << workers << " workers";
    }
    const std::vector<Surfel>& surfels = fusion.map().surfels();
    ASSERT_EQ(surfels.size(), one.surfels.size()) << workers << " workers";
    std::size_t differing = 0;
    for (std::size_t i = 0; i < surfels.size(); ++i) {
      const Surfel &a = one.surfels[i], &b = surfels[i];
      if (a.position != b.position || a.normal != b.normal || a.colour != b.colour ||
          a.confidence != b.confidence || a.radius != b.radius)
        ++differing;
    }
    EXPECT_EQ(differing, 0u) << workers << " workers";
  }
}

TEST(SurfelFusionTest, OpenCvBackendAlsoTracksTheSyntheticTrajectory) {
  auto source = OpenSource("synthetic:room-static?frames=60");
  ASSERT_TRUE(source.ok());
  SurfelFusionOptions o;
  o.tracker_backend = TrackerBackend::kOpenCv;
  o.anchor_at_first_ground_truth = false;
  SurfelFusion fusion(o);
  ReconstructionRunOptions ro;
  ro.fusion = o;
  auto run = RunReconstruction(source->get(), &fusion, ro);
  ASSERT_TRUE(run.ok()) << run.status().ToString();
  ASSERT_TRUE(run->error.has_value());
  EXPECT_EQ(run->lost, 0);
  EXPECT_LT(run->error->ate_rmse_m, 0.03) << "ATE " << run->error->ate_rmse_m;
}

TEST(FrameToModelTrackerTest, OrthonormalizedRestoresARotation) {
  Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
  T.linear() = Eigen::AngleAxisf(0.3f, Eigen::Vector3f(1, 2, 3).normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3f(1, -2, 0.5f);
  Eigen::Isometry3f skewed = T;
  skewed.linear() *= 1.001f;  // what thousands of chained float products drift towards
  skewed.linear()(0, 1) += 1e-3f;
  const Eigen::Isometry3f fixed = Orthonormalized(skewed);
  EXPECT_LT((fixed.linear() * fixed.linear().transpose() - Eigen::Matrix3f::Identity()).norm(),
            1e-6f);
  EXPECT_LT((fixed.linear() - T.linear()).norm(), 2e-3f);
  EXPECT_TRUE(fixed.translation().isApprox(T.translation()));
}

TEST(FrameToModelTrackerTest, RecoversTheNextPoseFromAPerturbedStart) {
  const RgbdFrame f0 = SyntheticFrame(0), f1 = SyntheticFrame(1);
  const FramePyramid p0 = BuildFramePyramid(f0.depth_m, f0.rgb, f0.intrinsics);
  const FramePyramid p1 = BuildFramePyramid(f1.depth_m, f1.rgb, f1.intrinsics);
  const Eigen::Isometry3f T0 = f0.T_world_camera->cast<float>(),
                          T1 = f1.T_world_camera->cast<float>();
  SurfelMap map;
  map.Fuse(p0.levels[0], f0.rgb, T0, 0);
  ModelPrediction prediction;
  map.Predict(T0, p1.levels[0].intrinsics, false, 2, &prediction);
  FrameToModelTracker tracker;
  for (int axis = 0; axis < 3; ++axis) {
    Eigen::Isometry3f start = T0;
    start.linear() = start.linear() * Eigen::AngleAxisf(0.5f * static_cast<float>(M_PI) / 180.0f,
                                                        Eigen::Vector3f::Unit(axis))
                                          .toRotationMatrix();
    start.translation() += 0.01f * Eigen::Vector3f::Unit((axis + 1) % 3);
    const TrackResult r = tracker.Track(p1, prediction, T0, start);
    ASSERT_TRUE(r.ok) << r.reason;
    EXPECT_LT((r.T_world_camera.translation() - T1.translation()).norm(), 1e-3f) << "axis " << axis;
    EXPECT_LT(Eigen::AngleAxisf(r.T_world_camera.linear().transpose() * T1.linear()).angle(),
              1e-3f);
    EXPECT_GT(r.inlier_fraction, 0.9f);
    EXPECT_GT(r.conditioning, 1e-4f);  // healthy frames: >= 3.6e-4 on every sequence measured
  }
}

// The tracker measures each term's residual scale (σ = √(π/2) mean |r|) and weighs the next
// pass with it: colour noise added to the frame shows in its photometric scale (the rendered
// room's shading and the map's averaged colours already differ by about 0.05), the geometry's
// scale stays, and the pose is still recovered.
TEST(FrameToModelTrackerTest, ItMeasuresTheResidualScalesItWeighsWith) {
  const RgbdFrame f0 = SyntheticFrame(0), f1 = SyntheticFrame(1);
  const FramePyramid p0 = BuildFramePyramid(f0.depth_m, f0.rgb, f0.intrinsics);
  const Eigen::Isometry3f T0 = f0.T_world_camera->cast<float>(),
                          T1 = f1.T_world_camera->cast<float>();
  SurfelMap map;
  map.Fuse(p0.levels[0], f0.rgb, T0, 0);
  ModelPrediction prediction;
  map.Predict(T0, p0.levels[0].intrinsics, false, 2, &prediction);
  // The same noise on the three channels is that much noise on the luma.
  constexpr double kNoise = 0.15;
  cv::Mat grey_noise(f1.rgb.size(), CV_32FC1), noise3, noisy;
  cv::RNG(7).fill(grey_noise, cv::RNG::NORMAL, 0.0, kNoise * 255.0);
  cv::merge(std::vector<cv::Mat>{grey_noise, grey_noise, grey_noise}, noise3);
  f1.rgb.convertTo(noisy, CV_32FC3);
  noisy += noise3;
  noisy.convertTo(noisy, CV_8UC3);
  const FramePyramid clean_frame = BuildFramePyramid(f1.depth_m, f1.rgb, f1.intrinsics);
  const FramePyramid noisy_frame = BuildFramePyramid(f1.depth_m, noisy, f1.intrinsics);
  const TrackResult clean = FrameToModelTracker().Track(clean_frame, prediction, T0, T0);
  const TrackResult with_noise = FrameToModelTracker().Track(noisy_frame, prediction, T0, T0);
  ASSERT_TRUE(clean.ok) << clean.reason;
  ASSERT_TRUE(with_noise.ok) << with_noise.reason;
  EXPECT_GT(clean.icp_sigma_m, 0.0f);
  EXPECT_LT(clean.icp_sigma_m, 0.005f) << "exact depth: millimetres at most";
  EXPECT_GT(clean.rgb_sigma, 0.0f);
  EXPECT_GT(with_noise.rgb_sigma, 2.0f * clean.rgb_sigma);
  EXPECT_NEAR(with_noise.rgb_sigma, std::hypot(kNoise, clean.rgb_sigma), 0.3 * kNoise)
      << "the added noise, measured";
  EXPECT_LT(with_noise.icp_sigma_m, 0.005f);
  EXPECT_LT((with_noise.T_world_camera.translation() - T1.translation()).norm(), 2e-3f);
  EXPECT_LT((clean.T_world_camera.translation() - T1.translation()).norm(), 2e-3f);
}

// A flat untextured wall fixes only the motion along its normal and the two tilts: the slide
// along it and the turn about its normal are not observed, so the estimate is not trusted.
TEST(FrameToModelTrackerTest, AFlatUntexturedWallIsRejectedAsIllConditioned) {
  const Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const RgbdFrame f = PlaneFrame(T, Eigen::Vector4d(0, 0, 1, -2));  // z = 2 m, uniform grey
  const FramePyramid p = BuildFramePyramid(f.depth_m, f.rgb, f.intrinsics);
  SurfelMap map;
  map.Fuse(p.levels[0], f.rgb, T.cast<float>(), 0);
  ModelPrediction prediction;
  map.Predict(T.cast<float>(), p.levels[0].intrinsics, false, 2, &prediction);
  FrameToModelTracker tracker;
  const TrackResult r = tracker.Track(p, prediction, T.cast<float>(), T.cast<float>());
  EXPECT_GT(r.inlier_fraction, 0.9f);  // every pixel matches: only the conditioning tells
  EXPECT_LT(r.conditioning, 1e-5f);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.reason.find("ill-conditioned"), std::string::npos) << r.reason;
}

// A sensor drop-out (three frames without depth) mid-sequence: those frames are not fused, their
// poses continue the last motion, and tracking picks up again after them.
TEST(SurfelFusionTest, ADepthDropOutFallsBackToTheMotionModel) {
  auto source = OpenSource("synthetic:room-static?width=320&height=240&frames=50");
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  SurfelFusion fusion;
  double worst_dropout_m = 0, worst_after_m = 0;
  std::int64_t lost = 0;
  // Errors relative to the last frame before the drop-out (the absolute error at 320x240 is a
  // few millimetres already there).
  Eigen::Isometry3d before_estimate, before_truth;
  for (std::int64_t i = 0; i < 50; ++i) {
    auto frame = (*source)->ReadFrame(i);
    ASSERT_TRUE(frame.ok());
    const bool dropout = i >= 30 && i < 33;
    if (dropout) frame->depth_m.setTo(cv::Scalar(0.0f));
    const std::size_t surfels = fusion.map().size();
    auto r = fusion.Process(*frame);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    const Eigen::Isometry3d estimate = r->T_world_camera.cast<double>();
    if (i == 29) before_estimate = estimate, before_truth = *frame->T_world_camera;
    const double error_m = ((before_estimate.inverse() * estimate).translation() -
                            (before_truth.inverse() * *frame->T_world_camera).translation())
                               .norm();
    if (dropout) {
      EXPECT_TRUE(r->lost) << "frame " << i;
      EXPECT_EQ(fusion.map().size(), surfels) << "a lost frame was fused";
      worst_dropout_m = std::max(worst_dropout_m, error_m);
    } else if (i >= 33) {
      worst_after_m = std::max(worst_after_m, error_m);
    }
    lost += r->lost;
  }
  EXPECT_EQ(lost, 3);
  // Measured 0.4 mm for both; holding the pose instead is 2.3 cm off by the third frame.
  EXPECT_LT(worst_dropout_m, 0.003) << "motion model during the drop-out";
  EXPECT_LT(worst_after_m, 0.003) << "after the drop-out";
}

TEST(SurfelFusionTest, ALostFrameKeepsThePoseAndLeavesTheMapAlone) {
  SurfelFusion fusion;
  const RgbdFrame f0 = SyntheticFrame(0);
  ASSERT_TRUE(fusion.Process(f0).ok());
  const std::size_t n = fusion.map().size();
  // A frame of a different place (a plane far from the room's surfaces).
  RgbdFrame bad = PlaneFrame(*f0.T_world_camera, Eigen::Vector4d(0, 0, 1, -100));
  bad.depth_m.setTo(cv::Scalar(0.6f));
  auto r = fusion.Process(bad);
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->lost);
  EXPECT_FALSE(r->lost_reason.empty());
  EXPECT_EQ(fusion.map().size(), n);
  EXPECT_TRUE(r->T_world_camera.isApprox(f0.T_world_camera->cast<float>(), 1e-5f));
  EXPECT_EQ(fusion.frames_lost(), 1);
}

TEST(TrajectoryMetricsTest, AteIsInvariantToARigidOffsetAndRpeSeesDrift) {
  std::vector<Eigen::Isometry3d> truth, moved, drift;
  Eigen::Isometry3d offset = Eigen::Isometry3d::Identity();
  offset.linear() =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  offset.translation() = Eigen::Vector3d(3, -1, 2);
  for (int i = 0; i < 50; ++i) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(0.1 * i, 0.02 * i * i / 50.0, std::sin(i * 0.1));
    T.linear() = Eigen::AngleAxisd(0.05 * i, Eigen::Vector3d::UnitY()).toRotationMatrix();
    truth.push_back(T);
    moved.push_back(offset * T);
    Eigen::Isometry3d D = T;
    D.translation().x() += 0.001 * i;  // 1 mm per frame of drift
    drift.push_back(D);
  }
  auto e = CompareTrajectories(moved, truth);
  ASSERT_TRUE(e.ok());
  EXPECT_LT(e->ate_rmse_m, 1e-9);
  EXPECT_LT(e->rpe_translation_rmse_m, 1e-9);
  auto d = CompareTrajectories(drift, truth);
  ASSERT_TRUE(d.ok());
  EXPECT_NEAR(d->rpe_translation_rmse_m, 0.001, 1e-6);
  EXPECT_GT(d->ate_rmse_m, 0.001);
  EXPECT_FALSE(CompareTrajectories(drift, {truth.begin(), truth.begin() + 10}).ok());
}

TEST(TrajectoryMetricsTest, AssociationPairsNearestSamplesOnceWithinTheGap) {
  // Estimate at 0, 0.1, ..., 0.9 s, pose i at x = i, and one more at 0.312 s (x = 100) that
  // competes with 0.3 s for the same reference sample and loses. The reference has the poses
  // 5 ms later, none near 0.5 s, in shuffled time order.
  const auto pose_at_x = [](double x) {
    dataset_io::StampedPose p;
    p.T_world_camera.translation() = Eigen::Vector3d(x, 0, 0);
    return p;
  };
  std::vector<dataset_io::StampedPose> estimate, reference;
  for (int i = 0; i < 10; ++i) {
    estimate.push_back(pose_at_x(i));
    estimate.back().t = 0.1 * i;
    if (i == 5) continue;
    reference.push_back(pose_at_x(i));
    reference.back().t = 0.1 * i + 0.005;
  }
  estimate.push_back(pose_at_x(100));
  estimate.back().t = 0.312;
  std::swap(reference[0], reference[3]);
  const AssociatedTrajectories pairs = AssociateByTime(estimate, reference, 0.02);
  ASSERT_EQ(pairs.estimate.size(), 9u);  // 0.5 s has nothing within 20 ms, 0.312 s lost
  for (std::size_t k = 0; k < pairs.estimate.size(); ++k) {
    EXPECT_EQ(pairs.estimate[k].translation().x(), pairs.reference[k].translation().x())
        << "pair " << k << " at " << pairs.estimate_times[k] << " s";
    if (k > 0) {
      EXPECT_GT(pairs.estimate_times[k], pairs.estimate_times[k - 1]);
    }
  }
  EXPECT_EQ(AssociateByTime(estimate, reference, 0.001).estimate.size(), 0u);
  // Paired like this, an estimate shifted in space and time scores as exact.
  auto e = CompareTrajectories(pairs.estimate, pairs.reference);
  ASSERT_TRUE(e.ok());
  EXPECT_LT(e->ate_rmse_m, 1e-9);
}

TEST(RealDataReconstructionTest, SevenScenesKitchenTracksWithinBound) {
  FR_REQUIRE_DATASET(dir, "7scenes_redkitchen");
  auto source = OpenSource("7scenes:" + dir);
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  ReconstructionRunOptions ro;
  ro.count = 100;
  SurfelFusion fusion(ro.fusion);
  auto run = RunReconstruction(source->get(), &fusion, ro);
  ASSERT_TRUE(run.ok()) << run.status().ToString();
  ASSERT_TRUE(run->error.has_value());
  // The bound stated in docs/reconstruction.md for frames 0–99.
  EXPECT_LT(run->error->ate_rmse_m, 0.05) << "ATE " << run->error->ate_rmse_m;
}

// ICL-NUIM's clean renders read through a Kinect's noise (a real room's textures, a
// structured-light sensor's depth): tracked as the clean renders are. The truth (the render
// poses, docs/reconstruction.md "ICL-NUIM against the poses it was rendered at") is not in
// ../shared, but the clean run is within 0.03 cm of it, so the noisy run's distance from the clean
// run bounds its own error. Without the depth pre-filter this run is lost from its second frame.
TEST(RealDataReconstructionTest, IclNuimThroughAKinectsNoiseTracksAsItsCleanRendersDo) {
  FR_REQUIRE_DATASET(dir, "icl_nuim_livingroom1");
  ReconstructionRunOptions ro;
  ro.count = 60;
  std::vector<Eigen::Isometry3d> trajectories[2];
  for (const bool noisy : {false, true}) {
    auto source = OpenSource("icl:" + dir + (noisy ? "?noise=kinect" : ""));
    ASSERT_TRUE(source.ok()) << source.status().ToString();
    SurfelFusion fusion(ro.fusion);
    auto run = RunReconstruction(source->get(), &fusion, ro);
    ASSERT_TRUE(run.ok()) << run.status().ToString();
    EXPECT_EQ(run->lost, 0) << (noisy ? "noisy" : "clean");
    trajectories[noisy] = run->estimate;
  }
  auto apart = CompareTrajectories(trajectories[1], trajectories[0]);
  ASSERT_TRUE(apart.ok()) << apart.status().ToString();
  EXPECT_TRUE(std::isfinite(apart->ate_rmse_m));
  EXPECT_LT(apart->ate_rmse_m, 0.002)
      << "the noisy run is " << apart->ate_rmse_m << " m from the clean one";
}

}  // namespace
}  // namespace fr::recon
