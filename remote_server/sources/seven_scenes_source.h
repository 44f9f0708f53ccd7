// SevenScenesSource: Microsoft 7-Scenes / 3DMatch directories: frame-XXXXXX.color.{jpg,png},
// frame-XXXXXX.depth.png (millimetres, 0 and 65535 invalid), frame-XXXXXX.pose.txt (4x4
// camera-to-world, row-major), camera-intrinsics.txt (3x3 K). Frame i of the stream is
// frame-<first + i>; a number missing from the run is reported when read, not skipped silently.
// 7-Scenes has no timestamps: frames are stamped at 30 Hz from their number.
#pragma once

#include <memory>
#include <string>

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
  std::string FramePath(std::int64_t number, const std::string& suffix) const;

  std::string dir_;
  SourceInfo info_;
  std::int64_t first_number_ = 0;
  double depth_scale_ = 1000.0;
};

}  // namespace fr
