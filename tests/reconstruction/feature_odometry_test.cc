// FeatureOdometry on the synthetic room's views (exact poses), and SurfelFusion recovering a
// camera that moves further between frames than the dense tracker converges from.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/units.h"
#include "remote_server/reconstruction/feature_odometry.h"
#include "remote_server/reconstruction/reconstruction_run.h"
#include "remote_server/reconstruction/surfel_fusion.h"
#include "remote_server/sources/source_factory.h"
#include "tests/support/test_support.h"

namespace fr::recon {
namespace {

constexpr const char* kRoom = "synthetic:room-static?noise=kinect&speed=10&frames=200";

RgbdFrame RoomFrame(std::int64_t index) {
  auto source = testing::ValueOrDie(OpenSource(kRoom), kRoom);
  return testing::ValueOrDie(source->ReadFrame(index), kRoom);
}

PyramidLevel Level0(const RgbdFrame& f) {
  FramePyramidOptions o;
  o.levels = 1;
  return BuildFramePyramid(f.depth_m, f.rgb, f.intrinsics, o).levels[0];
}

struct PoseError {
  double translation_m, rotation_deg;
};
PoseError Difference(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  const Eigen::Isometry3d d = a.inverse() * b;
  return {d.translation().norm(), RadToDeg(Eigen::AngleAxisd(d.linear()).angle())};
}

// Two noisy views a few frames apart at ten times the room's speed: the features' motion is the
// true one to within the accuracy the dense tracker converges from.
TEST(FeatureOdometryTest, ItMeasuresALargeMotionBetweenTwoViews) {
  const FeatureOdometry odometry;
  const RgbdFrame a = RoomFrame(0), b = RoomFrame(4);
  const Eigen::Isometry3d truth = a.T_world_camera->inverse() * *b.T_world_camera;
  const PoseError apart = Difference(Eigen::Isometry3d::Identity(), truth);
  ASSERT_GT(apart.translation_m, 0.15) << "the views are far apart";
  ASSERT_GT(apart.rotation_deg, 5.0);
  const auto motion = odometry.Estimate(odometry.Describe(Level0(a)), odometry.Describe(Level0(b)));
  ASSERT_TRUE(motion.has_value());
  EXPECT_GE(motion->inliers, odometry.options().min_inliers);
  EXPECT_LE(motion->inliers, motion->matches);
  const PoseError e = Difference(motion->T_reference_frame.cast<double>(), truth);
  EXPECT_LT(e.translation_m, 0.03) << "true motion " << apart.translation_m << " m";
  EXPECT_LT(e.rotation_deg, 1.5) << "true motion " << apart.rotation_deg << " deg";
}

TEST(FeatureOdometryTest, TheSameViewIsNoMotionAndAnEmptyViewIsNoEstimate) {
  const FeatureOdometry odometry;
  const FeatureView view = odometry.Describe(Level0(RoomFrame(10)));
  ASSERT_FALSE(view.empty());
  ASSERT_EQ(view.pixels.size(), view.points.size());
  ASSERT_EQ(static_cast<std::size_t>(view.descriptors.rows), view.pixels.size());
  const auto same = odometry.Estimate(view, view);
  ASSERT_TRUE(same.has_value());
  const PoseError e =
      Difference(Eigen::Isometry3d::Identity(), same->T_reference_frame.cast<double>());
  EXPECT_LT(e.translation_m, 0.005);
  EXPECT_LT(e.rotation_deg, 0.2);
  // A black frame without depth has no keypoints; a frame of another part of the room matches
  // too little to give a motion.
  RgbdFrame black = RoomFrame(10);
  black.rgb.setTo(cv::Scalar::all(0));
  black.depth_m.setTo(cv::Scalar(0.0f));
  const FeatureView none = odometry.Describe(Level0(black));
  EXPECT_TRUE(none.empty());
  EXPECT_FALSE(odometry.Estimate(view, none).has_value());
  EXPECT_FALSE(odometry.Estimate(none, view).has_value());
  EXPECT_FALSE(odometry.Estimate(view, FeatureView{}).has_value());
}

TEST(FeatureOdometryTest, NonsenseOptionsAreRefusedByName) {
  EXPECT_TRUE(FeatureOdometryOptions{}.Validate().ok());
  FeatureOdometryOptions o;
  o.min_inliers = 3;
  EXPECT_NE(o.Validate().message().find("min_inliers"), std::string::npos);
  o = {};
  o.ratio = 1.5f;
  EXPECT_NE(o.Validate().message().find("ratio"), std::string::npos);
  SurfelFusionOptions f;
  f.features.reprojection_px = 0.0f;
  EXPECT_NE(f.Validate().message().find("reprojection_px"), std::string::npos);
}

struct JumpResult {
  std::int64_t lost = 0, recovered = 0;
  double worst_m = 0;  // position error of the frames from the jump on
};

// The noisy room at ten times its speed, frames 0..9, then the stream skips `skip` frames and
// goes on from there (frames dropped: the camera is suddenly tens of centimetres further on).
JumpResult RunWithAJump(int skip, bool recover) {
  SurfelFusionOptions o;
  o.recover_by_features = recover;
  SurfelFusion fusion(o);
  std::vector<std::int64_t> order;
  for (std::int64_t i = 0; i < 10; ++i) order.push_back(i);
  for (std::int64_t i = 10 + skip; i < 20 + skip; ++i) order.push_back(i);
  auto source = testing::ValueOrDie(OpenSource(kRoom), kRoom);
  JumpResult out;
  for (std::size_t n = 0; n < order.size(); ++n) {
    RgbdFrame frame = testing::ValueOrDie(source->ReadFrame(order[n]), kRoom);
    const auto r = testing::ValueOrDie(fusion.Process(frame), "process");
    if (n < 10) {
      EXPECT_FALSE(r.lost) << "frame " << order[n] << " before the jump: " << r.lost_reason;
      continue;
    }
    out.lost += r.lost ? 1 : 0;
    out.recovered += r.recovered ? 1 : 0;
    if (r.recovered) {
      EXPECT_GE(r.feature_inliers, o.features.min_inliers);
    }
    out.worst_m = std::max(out.worst_m, (r.T_world_camera.translation().cast<double>() -
                                         frame.T_world_camera->translation())
                                            .norm());
  }
  EXPECT_EQ(out.recovered, fusion.frames_recovered());
  return out;
}

// Measured: without the features' check the frame after the jump converges 28 cm off with 59 %
// of its pixels matching the map (85 % before) and the rest follow it; with it, two frames are
// tracked again from the features' motion and every frame stays within 6 mm.
TEST(SurfelFusionTest, ACameraThatJumpedIsRecoveredFromTheFeaturesMotion) {
  const JumpResult without = RunWithAJump(4, false);
  EXPECT_EQ(without.recovered, 0);
  EXPECT_GT(without.worst_m, 0.15) << "the dense tracker alone converges onto a wrong pose";
  const JumpResult with = RunWithAJump(4, true);
  EXPECT_GE(with.recovered, 1);
  EXPECT_EQ(with.lost, 0);
  EXPECT_LT(with.worst_m, 0.03) << "every frame from the jump on placed where it was";
}

// The 7-Scenes kitchen keeping every 16th frame (a Kinect at 1.9 frames/s): the dense tracker
// loses 9 of its 19 frames and the ATE is 38 cm (OpenCV's odometry 17 cm); from the features'
// motion none is lost, 2.3 cm.
TEST(SurfelFusionTest, TheKitchenAtEverySixteenthFrameIsTrackedWithTheFeatures) {
  FR_REQUIRE_DATASET(kitchen, "7scenes_redkitchen");
  const std::string dir = testing::MakeScratchDir("kitchen16");
  for (int i = 0; i < 300; i += 16) {
    char name[32];
    std::snprintf(name, sizeof name, "frame-%06d", i);
    for (const char* part : {".color.jpg", ".depth.png", ".pose.txt"}) {
      std::filesystem::create_symlink(kitchen + "/" + name + part, dir + "/" + name + part);
    }
  }
  std::filesystem::create_symlink(kitchen + "/camera-intrinsics.txt",
                                  dir + "/camera-intrinsics.txt");
  const std::string uri = "7scenes:" + dir;
  for (const bool recover : {false, true}) {
    ReconstructionRunOptions o;
    o.fusion.recover_by_features = recover;
    SurfelFusion fusion(o.fusion);
    auto source = testing::ValueOrDie(OpenSource(uri), uri.c_str());
    const ReconstructionRun run =
        testing::ValueOrDie(RunReconstruction(source.get(), &fusion, o), "run");
    ASSERT_EQ(run.frames.size(), 19u);
    ASSERT_TRUE(run.error.has_value());
    if (!recover) {
      EXPECT_GE(run.lost, 5) << "beyond the dense tracker's reach";
      EXPECT_GT(run.error->ate_rmse_m, 0.15);
    } else {
      EXPECT_GE(run.recovered, 1);
      EXPECT_EQ(run.lost, 0);
      EXPECT_LT(run.error->ate_rmse_m, 0.04);
    }
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace fr::recon
