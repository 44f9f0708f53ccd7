// Each reader on the real data in ../shared/datasets (skipped when absent).
#include <gtest/gtest.h>

#include "remote_server/sources/source_factory.h"
#include "tests/support/test_support.h"

namespace fr {
namespace {

void ExpectRigid(const Eigen::Isometry3d& T) {
  const Eigen::Matrix3d R = T.linear();
  EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-6);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-6);
  EXPECT_TRUE(T.translation().allFinite());
}

struct ReaderExpectation {
  std::string dataset, scheme;
  std::int64_t frames;
  double fx, fy, cx, cy;
  double min_valid_fraction;
};

void PrintTo(const ReaderExpectation& e, std::ostream* os) { *os << e.dataset; }

class RealDatasetReaderTest : public ::testing::TestWithParam<ReaderExpectation> {};

TEST_P(RealDatasetReaderTest, FramesIntrinsicsDepthAndPoses) {
  const ReaderExpectation& e = GetParam();
  FR_REQUIRE_DATASET(dir, e.dataset);
  auto source = OpenSource(e.scheme + ":" + dir);
  ASSERT_TRUE(source.ok()) << source.status();
  const SourceInfo& info = (*source)->info();
  EXPECT_EQ(info.frame_count, e.frames);
  EXPECT_TRUE(info.has_ground_truth);
  EXPECT_EQ(info.intrinsics.width, 640);
  EXPECT_EQ(info.intrinsics.height, 480);
  EXPECT_DOUBLE_EQ(info.intrinsics.fx, e.fx);
  EXPECT_DOUBLE_EQ(info.intrinsics.fy, e.fy);
  EXPECT_DOUBLE_EQ(info.intrinsics.cx, e.cx);
  EXPECT_DOUBLE_EQ(info.intrinsics.cy, e.cy);
  int poses = 0;
  std::int64_t last_ts = -1;
  for (std::int64_t i = 0; i < info.frame_count; i += 7) {
    auto f = (*source)->ReadFrame(i);
    ASSERT_TRUE(f.ok()) << f.status();
    EXPECT_EQ(f->rgb.type(), CV_8UC3);
    EXPECT_EQ(f->depth_m.type(), CV_32FC1);
    const DepthStats s = ComputeDepthStats(f->depth_m);
    EXPECT_GE(s.valid_fraction(), e.min_valid_fraction) << "frame " << i;
    EXPECT_GT(s.min_m, 0.2f);
    EXPECT_LT(s.max_m, 10.0f);
    EXPECT_GT(f->timestamp_us, last_ts);
    last_ts = f->timestamp_us;
    ASSERT_TRUE(f->T_world_camera.has_value()) << "frame " << i;
    ExpectRigid(*f->T_world_camera);
    ++poses;
  }
  EXPECT_EQ(poses, (e.frames + 6) / 7);
  EXPECT_EQ((*source)->ReadFrame(e.frames).status().code(), StatusCode::kOutOfRange);
}

INSTANTIATE_TEST_SUITE_P(Datasets, RealDatasetReaderTest,
                         ::testing::Values(ReaderExpectation{"icl_nuim_livingroom1", "icl", 211,
                                                             525, 525, 319.5, 239.5, 0.8},
                                           ReaderExpectation{"7scenes_redkitchen", "7scenes", 300,
                                                             585, 585, 320, 240, 0.6}),
                         [](const auto& param_info) {
                           return param_info.param.scheme == "icl" ? "IclNuim" : "SevenScenes";
                         });

TEST(RealDatasetReaderTest, IclPosesMoveSmoothly) {
  FR_REQUIRE_DATASET(dir, "icl_nuim_livingroom1");
  auto source = OpenSource("icl:" + dir);
  ASSERT_TRUE(source.ok());
  auto a = (*source)->ReadFrame(10), b = (*source)->ReadFrame(11);
  ASSERT_TRUE(a.ok() && b.ok());
  const double step = (a->T_world_camera->translation() - b->T_world_camera->translation()).norm();
  EXPECT_LT(step, 0.1);  // metres per frame of a hand-held trajectory
  EXPECT_NEAR(b->timestamp_us - a->timestamp_us, 33333, 1);  // frame numbers read at 30 Hz
}

}  // namespace
}  // namespace fr
