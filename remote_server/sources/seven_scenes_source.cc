#include "remote_server/sources/seven_scenes_source.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <regex>
#include <vector>

#include "remote_server/sources/dataset_io.h"

namespace fr {
namespace fs = std::filesystem;

StatusOr<std::unique_ptr<SevenScenesSource>> SevenScenesSource::Open(const std::string& dir,
                                                                     const SourceOptions& options,
                                                                     const std::string& uri) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return NotFoundError(dir + ": not a directory");
  auto src = std::unique_ptr<SevenScenesSource>(new SevenScenesSource());
  src->dir_ = dir;
  src->depth_scale_ = options.depth_scale > 0.0 ? options.depth_scale : 1000.0;
  // Every frame whose depth image exists, in number order: folders with gaps (every other
  // frame, a subsampled export) and any zero padding read as they are.
  const std::regex depth_name(R"((frame-(\d+))\.depth\.png)");
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    std::smatch m;
    const std::string name = entry.path().filename().string();
    if (std::regex_match(name, m, depth_name) && m[2].length() <= 12) {
      src->frames_.push_back({std::stoll(m[2].str()), m[1].str()});
    }
  }
  if (ec) return IoError(dir + ": " + ec.message());
  if (src->frames_.empty()) return NotFoundError(dir + ": no frame-XXXXXX.depth.png files");
  std::sort(src->frames_.begin(), src->frames_.end(),
            [](const Frame& a, const Frame& b) { return a.number < b.number; });
  for (std::size_t i = 1; i < src->frames_.size(); ++i) {
    if (src->frames_[i].number == src->frames_[i - 1].number) {
      return InvalidArgumentError(dir + ": " + src->frames_[i - 1].stem + " and " +
                                  src->frames_[i].stem + " have the same frame number");
    }
  }
  // The recording ran at 30 Hz; a folder that keeps every n-th frame plays at 30 / n.
  std::vector<std::int64_t> steps;
  for (std::size_t i = 1; i < src->frames_.size(); ++i)
    steps.push_back(src->frames_[i].number - src->frames_[i - 1].number);
  std::int64_t step = 1;
  if (!steps.empty()) {
    std::nth_element(steps.begin(), steps.begin() + steps.size() / 2, steps.end());
    step = std::max<std::int64_t>(1, steps[steps.size() / 2]);
  }
  const Frame& first = src->frames_.front();

  int width = 640, height = 480;
  {
    auto d =
        dataset_io::LoadDepthMetres(src->FramePath(first, ".depth.png"), src->depth_scale_, 0, 0);
    if (d.ok()) width = d->cols, height = d->rows;
  }
  CameraIntrinsics k;
  const std::string calib = (fs::path(dir) / "camera-intrinsics.txt").string();
  if (!options.intrinsics.empty()) {
    FR_ASSIGN_OR_RETURN(k,
                        dataset_io::ResolveIntrinsicsOverride(options.intrinsics, width, height));
  } else if (dataset_io::FileExists(calib)) {
    FR_ASSIGN_OR_RETURN(k, dataset_io::LoadIntrinsicsFile(calib, width, height));
  } else {
    FR_ASSIGN_OR_RETURN(k, IntrinsicsPreset("7scenes"));
    k.width = width, k.height = height;
  }
  if (options.colour_camera != "registered") {
    src->colour_registration_.emplace(k, SevenScenesKinectColourCamera(width, height));
  }
  src->info_.uri = uri;
  src->info_.kind = "7scenes";
  src->info_.intrinsics = k;
  src->info_.frame_count = static_cast<std::int64_t>(src->frames_.size());
  src->info_.has_ground_truth = dataset_io::FileExists(src->FramePath(first, ".pose.txt"));
  src->info_.nominal_rate_hz = kRecordingRateHz / static_cast<double>(step);
  return src;
}

std::string SevenScenesSource::FramePath(const Frame& frame, const std::string& suffix) const {
  return (fs::path(dir_) / (frame.stem + suffix)).string();
}

StatusOr<RgbdFrame> SevenScenesSource::ReadFrame(std::int64_t index) {
  if (index < 0 || index >= info_.frame_count) {
    return OutOfRangeError(dir_ + ": frame " + std::to_string(index) + " is past the end (" +
                           std::to_string(info_.frame_count) + " frames)");
  }
  const Frame& frame = frames_[static_cast<std::size_t>(index)];
  const auto& k = info_.intrinsics;
  RgbdFrame f;
  f.index = index;
  f.source_id = frame.number;
  f.timestamp_us = std::llround(static_cast<double>(frame.number) * 1e6 / kRecordingRateHz);
  f.intrinsics = k;
  FR_ASSIGN_OR_RETURN(
      f.depth_m, dataset_io::LoadDepthMetres(FramePath(frame, ".depth.png"), depth_scale_, k.width,
                                             k.height, 65535));
  std::string colour = FramePath(frame, ".color.png");
  if (!dataset_io::FileExists(colour)) colour = FramePath(frame, ".color.jpg");
  if (!dataset_io::FileExists(colour)) {
    return NotFoundError(FramePath(frame, ".color.png") + " (or .color.jpg): missing colour image");
  }
  FR_ASSIGN_OR_RETURN(f.rgb, dataset_io::LoadColourRgb(colour, k.width, k.height));
  if (colour_registration_) {
    FR_ASSIGN_OR_RETURN(f.rgb, colour_registration_->Apply(f.rgb, f.depth_m, colour));
  }
  if (info_.has_ground_truth) {
    FR_ASSIGN_OR_RETURN(f.T_world_camera,
                        dataset_io::LoadPoseMatrix(FramePath(frame, ".pose.txt")));
  }
  return f;
}

}  // namespace fr
