// The reconstruction options: defaults valid, nonsense refused by name, and SurfelFusion refuses
// to run on invalid options.
#include <gtest/gtest.h>

#include "remote_server/reconstruction/reconstruction_run.h"
#include "remote_server/reconstruction/surfel_fusion.h"

namespace fr::recon {
namespace {

TEST(ReconstructionOptionsTest, DefaultsAreValidAndNonsenseIsRefused) {
  EXPECT_TRUE(TrackerOptions{}.Validate().ok());
  EXPECT_TRUE(FramePyramidOptions{}.Validate().ok());
  EXPECT_TRUE(SurfelMapOptions{}.Validate().ok());
  EXPECT_TRUE(SurfelFusionOptions{}.Validate().ok());
  EXPECT_TRUE(ReconstructionRunOptions{}.Validate().ok());
  SurfelFusionOptions o;
  o.tracker.iterations = {2, 2, 2, 2, 2};  // five levels on a four-level pyramid
  EXPECT_NE(o.Validate().message().find("levels"), std::string::npos);
  o = {};
  o.map.min_view_cosine = 0.0f;
  EXPECT_NE(o.Validate().message().find("min_view_cosine"), std::string::npos);
  o = {};
  o.tracker.min_inlier_fraction = 2.0f;
  EXPECT_NE(o.Validate().message().find("min_inlier_fraction"), std::string::npos);
}

TEST(ReconstructionOptionsTest, FusionRefusesToRunOnInvalidOptions) {
  SurfelFusionOptions o;
  o.pyramid.max_depth_m = -1.0f;
  SurfelFusion fusion(o);
  RgbdFrame frame;
  frame.depth_m = cv::Mat(48, 64, CV_32FC1, cv::Scalar(1.0f));
  frame.rgb = cv::Mat(48, 64, CV_8UC3, cv::Scalar::all(100));
  frame.intrinsics.width = 64, frame.intrinsics.height = 48;
  frame.intrinsics.cx = 31.5, frame.intrinsics.cy = 23.5;
  const auto r = fusion.Process(frame);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("max_depth_m"), std::string::npos);
}

}  // namespace
}  // namespace fr::recon
