#include "remote_server/sources/seven_scenes_source.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <regex>

#include "remote_server/sources/internal/dataset_io.h"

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
  const std::regex depth_name(R"(frame-(\d{6})\.depth\.png)");
  std::int64_t lo = -1, hi = -1;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    std::smatch m;
    const std::string name = entry.path().filename().string();
    if (std::regex_match(name, m, depth_name)) {
      const std::int64_t n = std::stoll(m[1].str());
      lo = lo < 0 ? n : std::min(lo, n);
      hi = std::max(hi, n);
    }
  }
  if (lo < 0) return NotFoundError(dir + ": no frame-XXXXXX.depth.png files");
  src->first_number_ = lo;

  int width = 640, height = 480;
  {
    auto d = internal::LoadDepthMetres(src->FramePath(lo, ".depth.png"), src->depth_scale_, 0, 0);
    if (d.ok()) width = d->cols, height = d->rows;
  }
  CameraIntrinsics k;
  const std::string calib = (fs::path(dir) / "camera-intrinsics.txt").string();
  if (!options.intrinsics.empty()) {
    FR_ASSIGN_OR_RETURN(k, internal::ResolveIntrinsicsOverride(options.intrinsics, width, height));
  } else if (internal::FileExists(calib)) {
    FR_ASSIGN_OR_RETURN(k, internal::LoadIntrinsicsFile(calib, width, height));
  } else {
    FR_ASSIGN_OR_RETURN(k, IntrinsicsPreset("7scenes"));
    k.width = width, k.height = height;
  }
  src->info_.uri = uri;
  src->info_.kind = "7scenes";
  src->info_.intrinsics = k;
  src->info_.frame_count = hi - lo + 1;
  src->info_.has_ground_truth = internal::FileExists(src->FramePath(lo, ".pose.txt"));
  src->info_.nominal_rate_hz = 30.0;
  return src;
}

std::string SevenScenesSource::FramePath(std::int64_t number, const std::string& suffix) const {
  char name[64];
  std::snprintf(name, sizeof(name), "frame-%06lld", static_cast<long long>(number));
  return (fs::path(dir_) / (std::string(name) + suffix)).string();
}

StatusOr<RgbdFrame> SevenScenesSource::ReadFrame(std::int64_t index) {
  if (index < 0 || index >= info_.frame_count) {
    return OutOfRangeError(dir_ + ": frame " + std::to_string(index) + " is past the end (" +
                           std::to_string(info_.frame_count) + " frames)");
  }
  const std::int64_t number = first_number_ + index;
  const auto& k = info_.intrinsics;
  RgbdFrame f;
  f.index = index;
  f.timestamp_us = std::llround(static_cast<double>(number) * 1e6 / info_.nominal_rate_hz);
  f.intrinsics = k;
  FR_ASSIGN_OR_RETURN(f.depth_m, internal::LoadDepthMetres(FramePath(number, ".depth.png"),
                                                           depth_scale_, k.width, k.height, 65535));
  std::string colour = FramePath(number, ".color.png");
  if (!internal::FileExists(colour)) colour = FramePath(number, ".color.jpg");
  FR_ASSIGN_OR_RETURN(f.rgb, internal::LoadColourRgb(colour, k.width, k.height));
  if (info_.has_ground_truth) {
    FR_ASSIGN_OR_RETURN(f.T_world_camera, internal::LoadPoseMatrix(FramePath(number, ".pose.txt")));
  }
  return f;
}

}  // namespace fr
