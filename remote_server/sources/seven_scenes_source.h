// SevenScenesSource: Microsoft 7-Scenes / 3DMatch directories: frame-XXXXXX.color.{jpg,png},
// frame-XXXXXX.depth.png (millimetres, 0 and 65535 invalid), frame-XXXXXX.pose.txt (4x4
// camera-to-world, row-major), camera-intrinsics.txt (3x3 K). The stream is every frame whose
// depth image exists, in number order (any zero padding; gaps, e.g. every other frame, are
// fine) and each frame keeps its number as RgbdFrame::source_id. 7-Scenes has no timestamps:
// frames are stamped at 30 Hz from their number, and a folder that keeps every n-th frame plays
// at 30 / n Hz (n the median step between numbers). The folders hold the Kinect's colour image
// as its colour camera took it, not registered to the depth: by default it is resampled onto the
// depth pixels (SourceOptions::colour_camera "kinect1", colour_registration.h); "registered"
// reads it as stored. The intrinsics and poses are the depth camera's.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "remote_server/sources/colour_registration.h"
#include "remote_server/sources/rgbd_source.h"
#include "remote_server/sources/source_options.h"

namespace fr {

class SevenScenesSource final : public RgbdSource {
 public:
  static StatusOr<std::unique_ptr<SevenScenesSource>> Open(const std::string& dir,
                                                           const SourceOptions& options,
                                                           const std::string& uri);

  const SourceInfo& info() const override { return info_; }
  StatusOr<RgbdFrame> ReadFrame(std::int64_t index) override;

 private:
  SevenScenesSource() = default;
  struct Frame {
    std::int64_t number = 0;
    std::string stem;  // "frame-000015"
  };
  static constexpr double kRecordingRateHz = 30.0;
  std::string FramePath(const Frame& frame, const std::string& suffix) const;

  std::string dir_;
  SourceInfo info_;
  std::vector<Frame> frames_;
  double depth_scale_ = 1000.0;
  std::optional<ColourRegistration> colour_registration_;  // none: colour read as stored
};

}  // namespace fr
