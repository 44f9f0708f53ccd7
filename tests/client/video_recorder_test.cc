// VideoRecorder: frames land in the slot of the time they were shown, gaps repeat the frame
// before, and bad paths, sizes and extensions are named.
#include "user_client/video_recorder.h"

#include <filesystem>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/videoio.hpp>

#include "tests/support/test_support.h"

namespace fr {
namespace {

cv::Mat Solid(int r, int g, int b) { return cv::Mat(48, 64, CV_8UC3, cv::Scalar(r, g, b)); }

std::vector<cv::Mat> ReadAll(const std::string& path) {
  std::vector<cv::Mat> frames;
  cv::VideoCapture capture(path, cv::CAP_FFMPEG);
  cv::Mat f;
  while (capture.read(f)) frames.push_back(f.clone());
  return frames;
}

// The red channel of the frame's mean (the capture returns BGR).
double MeanRed(const cv::Mat& bgr) { return cv::mean(bgr)[2]; }

TEST(VideoRecorderTest, FramesTakeTheSlotOfTheirDisplayTimeAndGapsRepeatThePreviousFrame) {
  const std::string path = testing::MakeScratchDir("video") + "/slots.avi";
  auto video = VideoRecorder::Open(path, 64, 48, 10.0);
  ASSERT_TRUE(video.ok()) << video.status();
  // Shown at 0 s, 0.1 s, again at 0.1 s (same slot: the video keeps the first), 0.5 s.
  ASSERT_TRUE((*video)->Write(Solid(40, 0, 0), 100.0).ok());
  ASSERT_TRUE((*video)->Write(Solid(100, 0, 0), 100.1).ok());
  ASSERT_TRUE((*video)->Write(Solid(160, 0, 0), 100.1).ok());
  ASSERT_TRUE((*video)->Write(Solid(220, 0, 0), 100.5).ok());
  EXPECT_EQ((*video)->frames_written(), 6);
  ASSERT_TRUE((*video)->Close().ok());
  const std::vector<cv::Mat> frames = ReadAll(path);
  ASSERT_EQ(frames.size(), 6u);
  // Slots 2..4 show what was on screen from 0.1 s to 0.5 s: the later of the two frames.
  const double expected[] = {40, 100, 160, 160, 160, 220};
  for (std::size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(frames[i].cols, 64);
    EXPECT_NEAR(MeanRed(frames[i]), expected[i], 8.0) << "video frame " << i;
  }
}

TEST(VideoRecorderTest, ALongStallIsFilledForAtMostTheFillLimit) {
  const std::string path = testing::MakeScratchDir("video") + "/stall.mp4";
  auto video = VideoRecorder::Open(path, 64, 48, 10.0);
  ASSERT_TRUE(video.ok()) << video.status();
  ASSERT_TRUE((*video)->Write(Solid(200, 200, 200), 0.0).ok());
  ASSERT_TRUE((*video)->Write(Solid(50, 50, 50), 60.0).ok());
  EXPECT_EQ((*video)->frames_written(), 2 + static_cast<int>(VideoRecorder::kMaxFillS * 10));
  ASSERT_TRUE((*video)->Close().ok());
  EXPECT_EQ(ReadAll(path).size(), static_cast<std::size_t>((*video)->frames_written()))
      << "codec " << (*video)->codec();
}

TEST(VideoRecorderTest, BadExtensionsSizesAndPathsAreNamed) {
  const std::string dir = testing::MakeScratchDir("video");
  auto gif = VideoRecorder::Open(dir + "/out.gif", 64, 48, 30.0);
  ASSERT_FALSE(gif.ok());
  EXPECT_NE(gif.status().message().find(".gif"), std::string::npos) << gif.status();
  auto rate = VideoRecorder::Open(dir + "/out.mp4", 64, 48, 0.0);
  ASSERT_FALSE(rate.ok());
  EXPECT_NE(rate.status().message().find("frame rate"), std::string::npos) << rate.status();
  // A directory where the file's parent should be.
  std::filesystem::create_directories(dir + "/taken");
  auto path = VideoRecorder::Open(dir + "/taken", 64, 48, 30.0);
  EXPECT_FALSE(path.ok());
  auto video = VideoRecorder::Open(dir + "/size.avi", 64, 48, 30.0);
  ASSERT_TRUE(video.ok()) << video.status();
  const Status wrong = (*video)->Write(cv::Mat(10, 10, CV_8UC3), 0.0);
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.message().find("10x10"), std::string::npos) << wrong;
}

}  // namespace
}  // namespace fr
