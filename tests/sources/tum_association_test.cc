// TUM layout without associations.txt: rgb.txt + depth.txt associated by nearest timestamp.
#include <filesystem>
#include <fstream>
#include <iomanip>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "remote_server/sources/source_factory.h"
#include "tests/support/test_support.h"

namespace fr {
namespace {
namespace fs = std::filesystem;

TEST(TumAssociationTest, NearestTimestampWithinMaxGap) {
  const std::string dir = testing::MakeScratchDir("tum");
  fs::create_directories(fs::path(dir) / "rgb");
  fs::create_directories(fs::path(dir) / "depth");
  std::ofstream rgb(fs::path(dir) / "rgb.txt"), depth(fs::path(dir) / "depth.txt"),
      gt(fs::path(dir) / "groundtruth.txt");
  rgb << "# color images\n";
  depth << "# depth maps\n";
  rgb << std::fixed << std::setprecision(6);
  depth << std::fixed << std::setprecision(6);
  gt << std::fixed << std::setprecision(6);
  for (int i = 0; i < 5; ++i) {
    const double t = 1305031102.0 + i / 30.0;
    const std::string r = "rgb/" + std::to_string(i) + ".png";
    const std::string d = "depth/" + std::to_string(i) + ".png";
    cv::imwrite((fs::path(dir) / r).string(), cv::Mat(48, 64, CV_8UC3, cv::Scalar(10, 20, 30 + i)));
    cv::imwrite((fs::path(dir) / d).string(),
                cv::Mat(48, 64, CV_16UC1, cv::Scalar(5000 * (i + 1))));
    rgb << t + 0.004 << " " << r << "\n";
    // Frame 3's depth is 50 ms away from any colour image: it must not associate.
    depth << (i == 3 ? t + 0.05 : t) << " " << d << "\n";
  }
  for (int i = 0; i < 50; ++i) {  // 100 Hz ground truth moving along x at 1 m/s
    gt << 1305031101.9 + i * 0.01 << " " << (-0.1 + i * 0.01) << " 0 0 0 0 0 1\n";
  }
  rgb.close(), depth.close(), gt.close();
  auto s = OpenSource("tum:" + dir + "?intrinsics=32,32,31.5,23.5");
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ((*s)->info().frame_count, 4);
  EXPECT_TRUE((*s)->info().has_ground_truth);
  auto f = (*s)->ReadFrame(3);  // the 5th depth image (frame 3 was dropped)
  ASSERT_TRUE(f.ok()) << f.status();
  EXPECT_FLOAT_EQ(f->depth_m.at<float>(0, 0), 5.0f);
  EXPECT_EQ(f->rgb.at<cv::Vec3b>(0, 0)[0], 34);  // RGB order: R = 30 + 4
  ASSERT_TRUE(f->T_world_camera.has_value());
  // t = 1305031102 + 4/30 s -> x = t - 1305031102.0 (1 m/s from -0.1 at t0 - 0.1 s), interpolated.
  EXPECT_NEAR(f->T_world_camera->translation().x(), 4 / 30.0, 1e-5);
  EXPECT_NEAR((*s)->info().intrinsics.fx, 32.0, 1e-12);
}

}  // namespace
}  // namespace fr
