// The Brown–Conrady lens model (k1, k2, p1, p2 of CameraIntrinsics) in one place: the forward
// map of an ideal (pinhole) normalised coordinate to where the lens images it, its inverse, and
// a frame undistorter, so that every back-projection — raw clouds (BackProjector), the map's
// frame pyramid, the object layer — sees the same geometry.
//
//   x_d = x (1 + k1 r² + k2 r⁴) + 2 p1 x y + p2 (r² + 2 x²)
//   y_d = y (1 + k1 r² + k2 r⁴) + p1 (r² + 2 y²) + 2 p2 x y,      r² = x² + y²
#pragma once

#include <optional>

#include <Eigen/Core>

#include "core/camera_intrinsics.h"
#include "remote_server/sources/rgbd_frame.h"

namespace fr {

// Where the lens images the ideal normalised coordinate `x` (the model above).
Eigen::Vector2d DistortNormalised(const CameraIntrinsics& k, const Eigen::Vector2d& x);
// The model is one-to-one only while the distorted radius r (1 + k1 r² + k2 r⁴) still grows with
// r: up to the smallest r² > 0 where 1 + 3 k1 r² + 5 k2 r⁴ = 0 (infinity when it never turns).
// Beyond it a calibration fitted on the image's interior folds back: TUM fr1's k2 = -0.95 turns
// at r² = 0.55, inside its image corners (r² = 0.62).
double MaxValidRadius2(const CameraIntrinsics& k);
// The ideal normalised coordinate that the lens images at `x_distorted` (Newton's method on the
// model), or nothing where no ray inside the one-to-one region is imaged there.
std::optional<Eigen::Vector2d> UndistortNormalised(const CameraIntrinsics& k,
                                                   const Eigen::Vector2d& x_distorted);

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
