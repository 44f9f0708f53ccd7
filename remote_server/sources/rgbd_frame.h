// RgbdFrame: one registered colour + depth image pair as every RGB-D source delivers it.
//
// Conventions (fixed once for the project):
//  * rgb is CV_8UC3 in R, G, B channel order (not OpenCV's BGR; sources convert on load);
//  * depth_m is CV_32FC1 in metres, 0 = invalid; registered to rgb (same size, same intrinsics);
//  * camera frame: x right, y down, z forward; T_world_camera maps camera to world coordinates.
#pragma once

#include <cstdint>
#include <optional>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "core/camera_intrinsics.h"

namespace fr {

struct RgbdFrame {
  std::int64_t index = 0;  // position in the source's stream, 0-based
  // The frame's own number where its files carry one (7-Scenes frame-000015 -> 15, an Open3D
  // folder's 00042.png -> 42), so gapped folders keep their numbering; -1 where they carry none.
  std::int64_t source_id = -1;
  std::int64_t timestamp_us = 0;  // capture time in microseconds (source clock)
  cv::Mat rgb;                    // CV_8UC3, RGB order
  cv::Mat depth_m;                // CV_32FC1, metres, 0 = invalid
  CameraIntrinsics intrinsics;
  std::optional<Eigen::Isometry3d> T_world_camera;  // ground truth when the source has it

  int width() const { return depth_m.cols; }
  int height() const { return depth_m.rows; }
};

// Valid-depth statistics of one frame (used by `rgbd_log info` and tests).
struct DepthStats {
  std::int64_t valid_pixels = 0;
  std::int64_t total_pixels = 0;
  float min_m = 0.0f;
  float max_m = 0.0f;
  double valid_fraction() const {
    return total_pixels > 0 ? static_cast<double>(valid_pixels) / total_pixels : 0.0;
  }
};
DepthStats ComputeDepthStats(const cv::Mat& depth_m);

}  // namespace fr
