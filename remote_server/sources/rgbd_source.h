// RgbdSource: the one interface behind which every RGB-D input sits (datasets, .klg logs,
// OpenNI2 cameras, the synthetic scene). Sources are created from a URI by OpenSource()
// (source_factory.h).
#pragma once

#include <cstdint>
#include <string>

#include "core/camera_intrinsics.h"
#include "core/status.h"
#include "remote_server/sources/rgbd_frame.h"

namespace fr {

struct SourceInfo {
  std::string uri;              // as given to OpenSource()
  std::string kind;             // "icl", "tum", "7scenes", "open3d", "klg", "openni2", "synthetic"
  CameraIntrinsics intrinsics;  // of every frame this source delivers
  std::int64_t frame_count = -1;  // -1 for live sources (no end known)
  bool has_ground_truth = false;  // frames carry T_world_camera
  double nominal_rate_hz = 30.0;  // capture rate the timestamps follow
};

class RgbdSource {
 public:
  virtual ~RgbdSource() = default;

  virtual const SourceInfo& info() const = 0;

  // Reads frame `index` (0-based). Recorded sources (datasets, logs, synthetic) are random
  // access. Live sources ignore gaps in `index` and return the next captured frame, labelled
  // `index`. Errors:
  //  * kOutOfRange: past the end of the stream;
  //  * any other code: this frame is bad (missing file, corrupt image, wrong size, bad pose
  //    line); the message names the file and line or frame, and the source stays usable, so the
  //    caller may skip to the next index.
  // Not thread-safe: one reader at a time.
  virtual StatusOr<RgbdFrame> ReadFrame(std::int64_t index) = 0;
};

}  // namespace fr
