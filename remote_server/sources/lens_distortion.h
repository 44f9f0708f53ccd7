// The frame undistorter: resamples a frame of a camera with a lens model (core/camera_geometry.h)
// onto the pinhole grid, so that the map's frame pyramid and the object layer work on pinhole
// pixels.
#pragma once

#include <optional>

#include "core/camera_geometry.h"
#include "remote_server/sources/rgbd_frame.h"

namespace fr {

// Resamples frames of one camera onto the ideal pinhole grid of the same fx, fy, cx, cy: pixel
// (u, v) of the result takes the source pixel where the lens images that pixel's ray. Depth by
// nearest neighbour (interpolating across a depth edge would invent surface), colour bilinear.
// The result's intrinsics carry no distortion; pixels whose rays lie outside the model's
// one-to-one region, or are imaged outside the sensor, have no depth. The maps are built once
// per intrinsics.
class LensUndistorter {
 public:
  // The frame itself (shared, not copied) when its intrinsics carry no distortion.
  RgbdFrame Apply(const RgbdFrame& frame);

 private:
  CameraIntrinsics maps_for_;
  bool built_ = false;
  cv::Mat map_x_, map_y_;
};

}  // namespace fr
