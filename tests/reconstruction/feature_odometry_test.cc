// FeatureOdometry on the synthetic room's views (exact poses), and SurfelFusion recovering a
// camera that moves further between frames than the dense tracker converges from.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <iterator>
#include <optional>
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

// OpenCV 4.6's SQPnP asserts (throws cv::Exception: "point_coordinate_variance >=
// POINT_VARIANCE_THRESHOLD", "++num_null_vectors_ <= 6") on some RANSAC inlier sets; the noisy
// ICL-NUIM renders without a depth filter reached it and ended the process. These are the matches
// of one such frame (reference keypoint x, y, z in metres, frame keypoint u, v; ORB finds a corner
// at several scales, so 3-D points repeat). Such a set is no estimate, as too few inliers are.
TEST(FeatureOdometryTest, ASetSqpnpRefusesIsNoEstimateNotAnException) {
  static constexpr float kMatches[][5] = {
      {-1.28015268f, -0.254198462f, 2.40458012f, 43.0f, 252.0f},
      {0.608875692f, -0.136686385f, 1.86390531f, 182.0f, 133.0f},
      {-1.27557254f, 0.281679392f, 2.40458012f, 38.0f, 137.0f},
      {-1.26992476f, -0.304511249f, 2.36842108f, 89.0f, 138.0f},
      {-0.768292606f, 0.158536583f, 2.56097555f, 172.0f, 273.0f},
      {-0.890082657f, 0.245454535f, 2.60330582f, 89.0f, 147.0f},
      {-0.713709652f, 0.0701612905f, 2.54032254f, 46.0f, 218.0f},
      {0.131944448f, 0.368055552f, 1.45833337f, 119.0f, 149.0f},
      {-0.880165339f, 0.300000012f, 2.60330582f, 148.0f, 209.0f},
      {-1.22195113f, -0.470731676f, 2.56097555f, 526.0f, 283.0f},
      {0.892727256f, 0.398181796f, 1.90909088f, 87.0f, 132.0f},
      {0.419999987f, 0.392903209f, 2.03225803f, 470.0f, 372.0f},
      {-0.890082657f, 0.245454535f, 2.60330582f, 90.0f, 181.0f},
      {-0.880165339f, 0.300000012f, 2.60330582f, 146.0f, 179.0f},
      {-1.27557254f, 0.281679392f, 2.40458012f, 40.0f, 171.0f},
      {-0.768292606f, 0.158536583f, 2.56097555f, 79.0f, 287.0f},
      {0.329605252f, 0.384868413f, 2.07236838f, 460.800018f, 368.400024f},
      {-0.890082657f, 0.245454535f, 2.60330582f, 88.8000031f, 145.200012f},
      {-0.880165339f, 0.300000012f, 2.60330582f, 60.0000038f, 152.400009f},
      {-1.22195113f, -0.470731676f, 2.56097555f, 525.600037f, 283.200012f},
      {-1.25769222f, 0.219230771f, 2.42307687f, 66.0f, 153.600006f},
      {-1.27557254f, 0.281679392f, 2.40458012f, 58.8000031f, 164.400009f},
      {-0.890082657f, 0.245454535f, 2.60330582f, 90.0f, 180.0f},
      {-0.880165339f, 0.300000012f, 2.60330582f, 40.8000031f, 182.400009f},
      {-0.880165339f, 0.300000012f, 2.60330582f, 63.6000023f, 188.400009f},
      {-1.2357142f, -0.402380943f, 2.5f, 69.6000061f, 243.600006f},
      {-1.24047613f, -0.34523809f, 2.5f, 163.200012f, 192.0f},
      {-1.24559999f, 0.309599996f, 2.51999998f, 91.2000046f, 205.200012f},
      {-1.27557254f, 0.281679392f, 2.40458012f, 43.2000008f, 206.400009f},
      {0.135882348f, 0.397058815f, 1.85294116f, 337.200012f, 351.600006f},
      {-0.9375f, 0.0675000027f, 2.625f, 70.8000031f, 255.600006f},
      {0.691189408f, -0.0462555028f, 1.38766515f, 448.800018f, 290.400024f},
      {-0.753658533f, 0.334146351f, 2.56097555f, 96.4800034f, 213.12001f},
      {-0.990983546f, -0.907377005f, 2.58196712f, 120.960007f, 182.880005f},
      {-0.999173522f, -0.820661128f, 2.60330582f, 119.520004f, 149.76001f},
      {-0.158450693f, 0.251408458f, 2.21830988f, 72.0f, 221.76001f},
      {-1.23170733f, -0.192682922f, 2.56097555f, 73.4400024f, 230.400009f},
      {-1.27557254f, 0.281679392f, 2.40458012f, 57.6000023f, 164.160004f},
      {-0.768292606f, 0.207317069f, 2.56097555f, 167.040009f, 161.279999f},
      {-1.22195113f, -0.470731676f, 2.56097555f, 525.600037f, 282.240021f},
      {0.246710524f, 0.392763138f, 2.07236838f, 514.944031f, 385.344025f},
      {-1.22195113f, -0.470731676f, 2.56097555f, 525.312073f, 283.392029f},
      {0.169834718f, -0.0533057861f, 1.30165291f, 127.872009f, 276.480042f},
      {-0.753658533f, 0.334146351f, 2.56097555f, 95.0400085f, 212.544022f},
      {-0.87520659f, 0.076859504f, 2.60330582f, 145.152008f, 169.344009f},
      {0.0810344815f, -0.0948275849f, 1.81034482f, 250.560028f, 293.76004f},
      {0.124309391f, -0.134254143f, 1.74033153f, 165.888016f, 133.056015f},
      {-1.22195113f, -0.470731676f, 2.56097555f, 526.694458f, 282.009644f},
      {-1.24015749f, -0.304724395f, 2.48031497f, 261.273651f, 284.083252f},
      {-0.734146297f, 0.373170704f, 2.56097555f, 182.476822f, 132.710419f},
      {-0.154225364f, 0.36549294f, 2.21830988f, 437.944427f, 353.341522f},
      {0.239597321f, 0.380536914f, 2.11409402f, 121.927711f, 166.717484f},
      {-1.22195113f, -0.470731676f, 2.56097555f, 527.523987f, 281.180237f},
      {-0.969421446f, -0.681818128f, 2.60330582f, 325.970001f, 226.43718f},
      {-0.480952352f, 0.366666645f, 1.66666663f, 186.624039f, 335.923279f},
      {-0.480952352f, 0.366666645f, 1.66666663f, 182.145081f, 337.41629f},
      {0.205357149f, 0.39464286f, 1.875f, 131.383331f, 173.187119f},
      {-1.22195113f, -0.470731676f, 2.56097555f, 525.533325f, 283.668549f},
      {0.100000001f, -0.13934426f, 1.72131145f, 155.27121f, 265.752655f},
      {-0.718548417f, 0.118548386f, 2.54032254f, 179.159088f, 262.766663f},
      {0.0988826826f, -0.139106154f, 1.75977659f, 146.313263f, 259.78067f},
      {-0.969421446f, -0.681818128f, 2.60330582f, 325.472351f, 226.934845f},
      {0.135882348f, 0.397058815f, 1.85294116f, 128.994553f, 211.40773f},
      {-0.748780489f, 0.329268277f, 2.56097555f, 150.493637f, 157.660004f}};
  FeatureView reference, frame;
  reference.intrinsics.width = frame.intrinsics.width = 640;
  reference.intrinsics.height = frame.intrinsics.height = 480;
  reference.intrinsics.fx = reference.intrinsics.fy = 525.0;
  reference.intrinsics.cx = 319.5, reference.intrinsics.cy = 239.5;
  frame.intrinsics = reference.intrinsics;
  const int n = static_cast<int>(std::size(kMatches));
  // Each match its own random descriptor, the same in both views: every match passes the ratio
  // test (random 256-bit rows are ~128 bits apart) and the matches are these.
  cv::Mat descriptors(n, 32, CV_8U);
  cv::RNG rng(7);
  rng.fill(descriptors, cv::RNG::UNIFORM, 0, 256);
  reference.descriptors = descriptors;
  frame.descriptors = descriptors.clone();
  for (const auto& m : kMatches) {
    reference.points.emplace_back(m[0], m[1], m[2]);
    reference.pixels.emplace_back(0.0f, 0.0f);
    frame.points.emplace_back(0.0f, 0.0f, 0.0f);
    frame.pixels.emplace_back(m[3], m[4]);
  }
  const FeatureOdometry odometry;
  std::optional<FeatureMotion> motion;
  ASSERT_NO_THROW(motion = odometry.Estimate(reference, frame));
  if (motion.has_value()) {
    EXPECT_GE(motion->inliers, odometry.options().min_inliers);
    EXPECT_TRUE(motion->T_reference_frame.matrix().allFinite());
  }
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
