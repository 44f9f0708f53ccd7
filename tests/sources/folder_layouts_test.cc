// The folder layouts users have: 7-Scenes folders with gaps and PNG colour, and the Open3D /
// Redwood layout; small made-up folders, each bad input named by file (and line or field).
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "remote_server/sources/open3d_source.h"
#include "remote_server/sources/source_factory.h"
#include "tests/support/test_support.h"

namespace fr {
namespace {
namespace fs = std::filesystem;

constexpr int kW = 80, kH = 60;

void WriteDepthMm(const fs::path& path, int mm) {
  ASSERT_TRUE(cv::imwrite(path.string(), cv::Mat(kH, kW, CV_16UC1, cv::Scalar(mm))));
}
void WriteColour(const fs::path& path, int red) {
  ASSERT_TRUE(cv::imwrite(path.string(), cv::Mat(kH, kW, CV_8UC3, cv::Scalar(0, 0, red))));
}
void WriteText(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::trunc) << text;
}
std::string PoseRows(double tx) {
  return "1 0 0 " + std::to_string(tx) + "\n0 1 0 0\n0 0 1 0\n0 0 0 1\n";
}

void ExpectMessageHas(const Status& s, const std::string& a, const std::string& b = "") {
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find(a), std::string::npos) << s;
  if (!b.empty()) {
    EXPECT_NE(s.message().find(b), std::string::npos) << s;
  }
}

// Every other frame from 15, PNG colour (one JPG), as a subsampled export looks.
std::string MakeGappedSevenScenes() {
  const fs::path dir = testing::MakeScratchDir("7s_gaps");
  for (int n : {15, 17, 19, 21}) {
    char stem[32];
    std::snprintf(stem, sizeof(stem), "frame-%06d", n);
    WriteDepthMm(dir / (std::string(stem) + ".depth.png"), 1000 + n);
    WriteColour(dir / (std::string(stem) + (n == 19 ? ".color.jpg" : ".color.png")), 10 * n);
    WriteText(dir / (std::string(stem) + ".pose.txt"), PoseRows(n));
  }
  return dir.string();
}

TEST(FolderLayoutTest, SevenScenesWithGapsReadsEveryFrameAndKeepsItsNumber) {
  const std::string dir = MakeGappedSevenScenes();
  auto s = OpenSource("7scenes:" + dir);
  ASSERT_TRUE(s.ok()) << s.status();
  const SourceInfo& info = (*s)->info();
  EXPECT_EQ(info.frame_count, 4);
  EXPECT_EQ(info.intrinsics.width, kW);
  EXPECT_TRUE(info.has_ground_truth);
  EXPECT_DOUBLE_EQ(info.nominal_rate_hz, 15.0) << "every other frame of a 30 Hz recording";
  const int numbers[] = {15, 17, 19, 21};
  for (int i = 0; i < 4; ++i) {
    auto f = (*s)->ReadFrame(i);
    ASSERT_TRUE(f.ok()) << f.status();
    EXPECT_EQ(f->source_id, numbers[i]);
    EXPECT_EQ(f->timestamp_us, std::llround(numbers[i] * 1e6 / 30.0));
    EXPECT_NEAR(f->depth_m.at<float>(0, 0), (1000 + numbers[i]) / 1000.0, 1e-6);
    EXPECT_NEAR(f->rgb.at<cv::Vec3b>(0, 0)[0], 10 * numbers[i], 3);  // RGB order; JPG is lossy
    ASSERT_TRUE(f->T_world_camera.has_value());
    EXPECT_DOUBLE_EQ(f->T_world_camera->translation().x(), numbers[i]);
  }
}

TEST(FolderLayoutTest, SevenScenesMissingColourOrBadPoseIsNamed) {
  const std::string dir = MakeGappedSevenScenes();
  fs::remove(fs::path(dir) / "frame-000017.color.png");
  WriteText(fs::path(dir) / "frame-000021.pose.txt", "1 0 0 0\n0 y 0 0\n");
  auto s = OpenSource("7scenes:" + dir);
  ASSERT_TRUE(s.ok()) << s.status();
  ExpectMessageHas((*s)->ReadFrame(1).status(), "frame-000017.color.png", "missing");
  ExpectMessageHas((*s)->ReadFrame(3).status(), "frame-000021.pose.txt:2", "'y'");
  EXPECT_TRUE((*s)->ReadFrame(2).ok());
}

// An Open3D / Redwood folder: color/*.jpg, depth/*.png, trajectory.log, camera_intrinsic.json.
std::string MakeOpen3dFolder(int frames, bool with_json = true) {
  const fs::path dir = testing::MakeScratchDir("open3d");
  fs::create_directories(dir / "color");
  fs::create_directories(dir / "depth");
  std::string log;
  for (int i = 0; i < frames; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "%05d", i);
    WriteColour(dir / "color" / (std::string(name) + ".jpg"), 40 + 20 * i);
    WriteDepthMm(dir / "depth" / (std::string(name) + ".png"), 1500 + i);
    log += std::to_string(i) + " " + std::to_string(i) + " " + std::to_string(frames) + "\n" +
           PoseRows(0.1 * i);
  }
  WriteText(dir / "trajectory.log", log);
  if (with_json) {
    WriteText(
        dir / "camera_intrinsic.json",
        R"({"width": 80, "height": 60, "intrinsic_matrix": [70.0, 0, 0, 0, 71.0, 0, 39.5, 29.5, 1]})");
  }
  return dir.string();
}

TEST(FolderLayoutTest, Open3dFolderReadsFramesPosesAndIntrinsics) {
  const std::string dir = MakeOpen3dFolder(3);
  auto s = OpenSource("open3d:" + dir);
  ASSERT_TRUE(s.ok()) << s.status();
  const SourceInfo& info = (*s)->info();
  EXPECT_EQ(info.kind, "open3d");
  EXPECT_EQ(info.frame_count, 3);
  EXPECT_TRUE(info.has_ground_truth);
  EXPECT_DOUBLE_EQ(info.intrinsics.fx, 70.0);
  EXPECT_DOUBLE_EQ(info.intrinsics.fy, 71.0);
  EXPECT_DOUBLE_EQ(info.intrinsics.cx, 39.5);
  EXPECT_DOUBLE_EQ(info.intrinsics.cy, 29.5);
  for (int i = 0; i < 3; ++i) {
    auto f = (*s)->ReadFrame(i);
    ASSERT_TRUE(f.ok()) << f.status();
    EXPECT_EQ(f->source_id, i);
    EXPECT_NEAR(f->depth_m.at<float>(5, 5), (1500 + i) / 1000.0, 1e-6);
    EXPECT_NEAR(f->rgb.at<cv::Vec3b>(5, 5)[0], 40 + 20 * i, 3);
    ASSERT_TRUE(f->T_world_camera.has_value());
    EXPECT_NEAR(f->T_world_camera->translation().x(), 0.1 * i, 1e-9);
  }
  EXPECT_FALSE((*s)->ReadFrame(3).ok());
}

TEST(FolderLayoutTest, Open3dWithoutJsonUsesThePrimeSenseDefaultAndSortsNamesAsNumbers) {
  const fs::path dir = testing::MakeScratchDir("open3d_plain");
  fs::create_directories(dir / "image");
  fs::create_directories(dir / "depth");
  for (int n : {10, 2, 1}) {  // unpadded: "10" sorts after "2"
    WriteColour(dir / "image" / ("rgb" + std::to_string(n) + ".png"), 10 * n);
    WriteDepthMm(dir / "depth" / ("depth" + std::to_string(n) + ".png"), 1000 + n);
  }
  auto s = OpenSource("open3d:" + dir.string());
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_FALSE((*s)->info().has_ground_truth);
  EXPECT_DOUBLE_EQ((*s)->info().intrinsics.fx, 525.0);
  EXPECT_DOUBLE_EQ((*s)->info().intrinsics.cx, 319.5);
  const int numbers[] = {1, 2, 10};
  for (int i = 0; i < 3; ++i) {
    auto f = (*s)->ReadFrame(i);
    ASSERT_TRUE(f.ok()) << f.status();
    EXPECT_EQ(f->source_id, numbers[i]);
    EXPECT_NEAR(f->rgb.at<cv::Vec3b>(0, 0)[0], 10 * numbers[i], 1) << "colour paired with depth";
    EXPECT_FALSE(f->T_world_camera.has_value());
  }
}

// Augmented ICL-NUIM as Open3D's dataset module lays it out (RedwoodIndoorLivingRoom1):
// colors/, depth/ (the renders' clean depth), depth_noisy/ (the same frames through a simulated
// Kinect) and the ground truth in livingroom1-traj.txt.
std::string MakeAugmentedIclNuimFolder(int frames) {
  const fs::path dir = testing::MakeScratchDir("augmented_icl");
  for (const char* sub : {"colors", "depth", "depth_noisy"}) fs::create_directories(dir / sub);
  std::string log;
  for (int i = 0; i < frames; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "%05d", i);
    WriteColour(dir / "colors" / (std::string(name) + ".jpg"), 60 + 30 * i);
    WriteDepthMm(dir / "depth" / (std::string(name) + ".png"), 2000 + i);
    WriteDepthMm(dir / "depth_noisy" / (std::string(name) + ".png"), 2100 + i);
    log += std::to_string(i) + " " + std::to_string(i) + " " + std::to_string(i + 1) + "\n" +
           PoseRows(-0.3 + 0.02 * i);
  }
  WriteText(dir / "livingroom1-traj.txt", log);
  return dir.string();
}

TEST(FolderLayoutTest, AugmentedIclNuimFolderReadsItsTrajectoryAndEitherDepth) {
  const std::string dir = MakeAugmentedIclNuimFolder(2);
  for (const bool noisy : {false, true}) {
    auto s = OpenSource("open3d:" + dir + (noisy ? "?depth=depth_noisy" : ""));
    ASSERT_TRUE(s.ok()) << s.status();
    EXPECT_EQ((*s)->info().frame_count, 2);
    EXPECT_TRUE((*s)->info().has_ground_truth) << "the poses of livingroom1-traj.txt";
    EXPECT_DOUBLE_EQ((*s)->info().intrinsics.fx, 525.0) << "the renders' camera";
    for (int i = 0; i < 2; ++i) {
      auto f = (*s)->ReadFrame(i);
      ASSERT_TRUE(f.ok()) << f.status();
      EXPECT_NEAR(f->depth_m.at<float>(3, 3), ((noisy ? 2100 : 2000) + i) / 1000.0, 1e-6);
      EXPECT_NEAR(f->rgb.at<cv::Vec3b>(3, 3)[0], 60 + 30 * i, 3);
      ASSERT_TRUE(f->T_world_camera.has_value());
      EXPECT_NEAR(f->T_world_camera->translation().x(), -0.3 + 0.02 * i, 1e-9);
    }
  }
}

TEST(FolderLayoutTest, AugmentedIclNuimBadInputsAreNamed) {
  const std::string dir = MakeAugmentedIclNuimFolder(2);
  ExpectMessageHas(OpenSource("open3d:" + dir + "?depth=depth_simulated").status(),
                   "no depth_simulated/ folder");
  ExpectMessageHas(OpenSource("open3d:" + dir + "?depth=../depth").status(), "depth must name",
                   "'../depth'");
  ExpectMessageHas(OpenSource("icl:" + dir + "?depth=depth_noisy").status(),
                   "applies to open3d folders only");
  fs::remove(fs::path(dir) / "depth_noisy" / "00001.png");
  ExpectMessageHas(OpenSource("open3d:" + dir + "?depth=depth_noisy").status(),
                   "2 colour images in colors/", "1 depth images in depth_noisy/");
  WriteText(fs::path(dir) / "livingroom1-traj.txt", "0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1\n");
  ExpectMessageHas(OpenSource("open3d:" + dir).status(), "livingroom1-traj.txt:4", "4 numbers");
  WriteText(fs::path(dir) / "office1-traj.txt", "0 0 1\n" + PoseRows(0));
  ExpectMessageHas(OpenSource("open3d:" + dir).status(), "several trajectories",
                   "office1-traj.txt");
}

TEST(FolderLayoutTest, Open3dBadInputsNameFileAndLineOrField) {
  {  // a depth image without its colour image
    const std::string dir = MakeOpen3dFolder(3);
    fs::remove(fs::path(dir) / "color" / "00001.jpg");
    ExpectMessageHas(OpenSource("open3d:" + dir).status(), "2 colour images in color/",
                     "3 depth images");
  }
  {  // a log block whose matrix has a short row
    const std::string dir = MakeOpen3dFolder(2);
    WriteText(fs::path(dir) / "trajectory.log", "0 0 2\n" + PoseRows(0) + "1 1 2\n1 0 0\n");
    ExpectMessageHas(OpenSource("open3d:" + dir).status(), "trajectory.log:7", "4 numbers");
  }
  {  // a block cut short
    const std::string dir = MakeOpen3dFolder(2);
    WriteText(fs::path(dir) / "trajectory.log", "0 0 2\n1 0 0 0\n0 1 0 0\n");
    ExpectMessageHas(OpenSource("open3d:" + dir).status(), "trajectory.log:3", "2 of the");
  }
  {  // more poses than frames
    const std::string dir = MakeOpen3dFolder(1);
    WriteText(fs::path(dir) / "trajectory.log", "0 0 2\n" + PoseRows(0) + "1 1 2\n" + PoseRows(1));
    ExpectMessageHas(OpenSource("open3d:" + dir).status(), "2 poses for 1 frames");
  }
  {  // intrinsics JSON: a missing field, a wrong size
    const std::string dir = MakeOpen3dFolder(1);
    WriteText(fs::path(dir) / "camera_intrinsic.json", R"({"width": 80, "height": 60})");
    ExpectMessageHas(OpenSource("open3d:" + dir).status(), "camera_intrinsic.json",
                     "intrinsic_matrix");
    WriteText(
        fs::path(dir) / "camera_intrinsic.json",
        R"({"width": 640, "height": 480, "intrinsic_matrix": [525, 0, 0, 0, 525, 0, 319.5, 239.5, 1]})");
    ExpectMessageHas(OpenSource("open3d:" + dir).status(), "640x480", "80x60");
    WriteText(fs::path(dir) / "camera_intrinsic.json", "{ not json");
    ExpectMessageHas(OpenSource("open3d:" + dir).status(), "camera_intrinsic.json", "JSON");
  }
  {  // no depth folder
    const fs::path dir = testing::MakeScratchDir("open3d_empty");
    fs::create_directories(dir / "color");
    ExpectMessageHas(OpenSource("open3d:" + dir.string()).status(), "no depth/ folder");
  }
}

}  // namespace
}  // namespace fr
