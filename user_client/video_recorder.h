// VideoRecorder: the rendered frames as a video file (OpenCV's FFmpeg backend), in real time.
//
// A stream's frames arrive at irregular times and some are dropped; a video has a fixed frame
// rate. Each frame is placed at the video slot of the time it was shown, and slots it skipped
// repeat the frame shown before — so the video plays back as the run looked, stalls included
// (a stall is filled for at most kMaxFillS; longer ones are cut).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include "core/status.h"

namespace fr {

class VideoRecorder {
 public:
  static constexpr double kMaxFillS = 2.0;

  // The extension picks container and codec: .mp4 / .mkv / .mov H.264 (MPEG-4 Part 2 where the
  // FFmpeg build has no H.264 encoder), .avi Motion JPEG. width x height is every frame's size.
  static StatusOr<std::unique_ptr<VideoRecorder>> Open(const std::string& path, int width,
                                                       int height, double fps);

  // Appends an RGB (CV_8UC3) frame of the opened size, shown at shown_at_s (any clock; only
  // differences are used).
  Status Write(const cv::Mat& rgb, double shown_at_s);

  // Finishes the file (also done by the destructor; errors are reported only here).
  Status Close();
  ~VideoRecorder();

  std::int64_t frames_written() const { return frames_written_; }
  const std::string& codec() const { return codec_; }

 private:
  VideoRecorder(std::string path, cv::Size size, double fps)
      : path_(std::move(path)), size_(size), fps_(fps) {}
  void Append(const cv::Mat& bgr);

  std::string path_;
  cv::Size size_;
  double fps_;
  std::string codec_;
  cv::VideoWriter writer_;
  cv::Mat last_bgr_;
  double first_s_ = 0.0;
  std::int64_t frames_written_ = 0;
};

}  // namespace fr
