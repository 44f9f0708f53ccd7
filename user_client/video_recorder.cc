#include "user_client/video_recorder.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <utility>

#include <opencv2/imgproc.hpp>

#include "core/files.h"

namespace fr {
namespace {

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

}  // namespace

StatusOr<std::unique_ptr<VideoRecorder>> VideoRecorder::Open(const std::string& path, int width,
                                                             int height, double fps) {
  const std::string what = "--save-video " + path;
  if (width <= 0 || height <= 0) return InvalidArgumentError(what + ": no frame size");
  if (!(fps > 0.0 && fps <= 240.0))
    return InvalidArgumentError(what + ": frame rate " + std::to_string(fps) + " outside (0, 240]");
  const std::string ext = Lower(std::filesystem::path(path).extension().string());
  std::vector<std::pair<std::string, int>> codecs;
  if (ext == ".mp4" || ext == ".mkv" || ext == ".mov") {
    codecs = {{"H.264", cv::VideoWriter::fourcc('a', 'v', 'c', '1')},
              {"MPEG-4", cv::VideoWriter::fourcc('m', 'p', '4', 'v')}};
  } else if (ext == ".avi") {
    codecs = {{"Motion JPEG", cv::VideoWriter::fourcc('M', 'J', 'P', 'G')}};
  } else {
    return InvalidArgumentError(what + ": unknown extension '" + ext +
                                "' (known: .mp4, .mkv, .mov, .avi)");
  }
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  FR_RETURN_IF_ERROR(MakeDirectories(parent.string(), what + ": directory"));
  auto r = std::unique_ptr<VideoRecorder>(new VideoRecorder(path, cv::Size(width, height), fps));
  for (const auto& [name, fourcc] : codecs) {
    if (r->writer_.open(path, cv::CAP_FFMPEG, fourcc, fps, r->size_, true) &&
        r->writer_.isOpened()) {
      r->codec_ = name;
      return r;
    }
  }
  return IoError(what + ": OpenCV's FFmpeg backend could not open it for writing (" +
                 std::to_string(width) + "x" + std::to_string(height) + ")");
}

void VideoRecorder::Append(const cv::Mat& bgr) {
  writer_.write(bgr);
  ++frames_written_;
}

Status VideoRecorder::Write(const cv::Mat& rgb, double shown_at_s) {
  if (!writer_.isOpened()) return IoError("--save-video " + path_ + ": closed");
  if (rgb.type() != CV_8UC3 || rgb.size() != size_) {
    return InvalidArgumentError("--save-video " + path_ + ": frame of " + std::to_string(rgb.cols) +
                                "x" + std::to_string(rgb.rows) + ", the video is " +
                                std::to_string(size_.width) + "x" + std::to_string(size_.height));
  }
  if (frames_written_ == 0) first_s_ = shown_at_s;
  const std::int64_t slot = std::llround((shown_at_s - first_s_) * fps_);
  // The slots since the previous frame show the previous frame (up to kMaxFillS of them).
  const std::int64_t max_fill = static_cast<std::int64_t>(kMaxFillS * fps_);
  for (std::int64_t filled = 0; !last_bgr_.empty() && frames_written_ < slot && filled < max_fill;
       ++filled) {
    Append(last_bgr_);
  }
  cv::cvtColor(rgb, last_bgr_, cv::COLOR_RGB2BGR);
  // A frame shown in the slot already filled replaces nothing: the video's time runs at most one
  // frame per slot, so two frames in one slot show the first.
  if (frames_written_ <= slot) Append(last_bgr_);
  return Status::Ok();
}

Status VideoRecorder::Close() {
  if (!writer_.isOpened()) return Status::Ok();
  writer_.release();
  std::error_code ec;
  const auto size = std::filesystem::file_size(path_, ec);
  if (ec || size == 0) return IoError("--save-video " + path_ + ": nothing was written");
  return Status::Ok();
}

VideoRecorder::~VideoRecorder() { (void)Close(); }

}  // namespace fr
