// TumLayoutWriter: writes any source to disk in the ICL-NUIM / TUM layout that TumLayoutSource
// reads back: rgb/N.png (lossless), depth/N.png (16-bit, scale 5000), associations.txt,
// groundtruth.txt (when frames carry poses) and calibration.txt.
#pragma once

#include <fstream>
#include <memory>
#include <string>

#include "remote_server/sources/rgbd_frame.h"

namespace fr {

class TumLayoutWriter {
 public:
  static StatusOr<std::unique_ptr<TumLayoutWriter>> Create(const std::string& dir,
                                                           const CameraIntrinsics& intrinsics,
                                                           double depth_scale = 5000.0);
  Status Append(const RgbdFrame& frame);
  std::int64_t frames_written() const { return frames_; }

 private:
  TumLayoutWriter() = default;
  std::string dir_;
  double depth_scale_ = 5000.0;
  std::ofstream associations_, groundtruth_;
  std::int64_t frames_ = 0;
};

}  // namespace fr
