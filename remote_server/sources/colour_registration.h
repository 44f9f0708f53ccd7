// Colour-to-depth registration: resamples the image of a colour camera that sits beside the
// depth camera (its own intrinsics, a fixed rigid offset) onto the depth camera's pixels, so that
// an RgbdFrame's rgb and depth_m describe the same rays (rgbd_frame.h). Sensors that register in
// hardware (OpenNI2 with registration on, TUM, ICL-NUIM, Redwood) need none of this; 7-Scenes
// ships the Kinect's two images raw: its colour camera has a 525 px focal length against the
// depth camera's 585 and sits 2.6 cm to the side, so that a colour pixel read at the depth
// pixel's coordinates is up to 40 px away from the ray the depth measures (docs/sources.md).
//
// For a depth pixel u with depth z:   X = z ray_d(u),  X_c = R X + t,  u_c = π_c(X_c)
// and the registered colour is the colour image sampled bilinearly at u_c. A pixel without depth
// takes the frame's median depth for z (its colour is only context for the photometric gradients
// beside it). Occlusion is not modelled: where a nearer surface hides a depth pixel from the
// colour camera (a band of about f_c t_x (1/z_far - 1/z_near) pixels behind a depth edge) the
// pixel takes the nearer surface's colour.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "core/camera_geometry.h"
#include "core/status.h"

namespace fr {

struct ColourCamera {
  CameraIntrinsics intrinsics;  // the colour camera's pinhole and lens model, its image size
  Eigen::Isometry3d T_colour_depth = Eigen::Isometry3d::Identity();  // depth -> colour frame
};

// The Kinect v1 colour camera of the 7-Scenes recordings: 525 px focal length at the image
// centre (COLMAP re-estimates 525.5 on redkitchen from the colour images alone; Brachmann et al.
// 2021), and the depth-to-colour transform of the LIRIS Kinect calibration that the same authors
// register 7-Scenes with (2.56 cm along x, 0.67 degrees). An image of another size scales the
// focal length with its width.
ColourCamera SevenScenesKinectColourCamera(int width = 640, int height = 480);

// Built once per pair of cameras; Apply is then one pass over the depth image and one remap.
class ColourRegistration {
 public:
  ColourRegistration(const CameraIntrinsics& depth, const ColourCamera& colour);

  const CameraIntrinsics& depth_intrinsics() const { return rays_.intrinsics(); }
  // `rgb` (CV_8UC3) at the colour camera's size, `depth_m` (CV_32FC1) at the depth camera's;
  // returns the colour on the depth camera's grid. `what` names the frame in errors.
  StatusOr<cv::Mat> Apply(const cv::Mat& rgb, const cv::Mat& depth_m,
                          const std::string& what) const;

 private:
  RayTable rays_;
  ColourCamera colour_;
  Eigen::Matrix3f R_;
  Eigen::Vector3f t_;
  std::vector<Eigen::Vector3f> rotated_rays_;  // R ray_d(u) per depth pixel
};

}  // namespace fr
