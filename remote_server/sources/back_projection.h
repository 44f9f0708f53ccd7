// BackProjector: depth + colour frame -> coloured point cloud, p = d(u) * K^-1 [u, 1]^T
// (undistorting pixel coordinates when the intrinsics carry k1, k2, p1, p2).
#pragma once

#include "core/camera_geometry.h"
#include "core/point_cloud.h"
#include "core/sample_spacing.h"
#include "core/status.h"
#include "remote_server/sources/rgbd_frame.h"

#include <vector>

namespace fr {

struct BackProjectionOptions {
  bool world_frame = true;   // transform by the frame's T_world_camera when it has one
  float min_depth_m = 0.0f;  // pixels with depth <= min or > max are skipped
  float max_depth_m = 1e9f;
  int stride = 1;  // every stride-th pixel in u and v (1 = all)
  Status Validate() const;
};

class BackProjector {
 public:
  // Precomputes the normalised ray of every pixel (the undistortion is done once, RayTable).
  explicit BackProjector(const CameraIntrinsics& intrinsics) : rays_(intrinsics) {}

  const CameraIntrinsics& intrinsics() const { return rays_.intrinsics(); }
  // Appends nothing else: `out` is overwritten. The frame's size must match the intrinsics.
  // `pixels` (optional) receives each point's pixel index v·width + u.
  void Project(const RgbdFrame& frame, const BackProjectionOptions& options, PointCloud* out,
               std::vector<std::uint32_t>* pixels = nullptr) const;
  // How far apart the points Project makes of `frame` are (in the frame they are made in): one
  // every `stride` pixels of the mean focal length.
  CaptureSpacing Spacing(const RgbdFrame& frame, const BackProjectionOptions& options) const;

 private:
  RayTable rays_;
};

}  // namespace fr
