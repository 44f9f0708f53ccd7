// FramePyramid: one RGB-D frame as the tracker and the surfel map need it — per level a vertex
// map and a normal map in the camera frame, an intensity image and its gradients, with the
// intrinsics of that level. Level 0 is the input resolution; each further level halves it.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "core/camera_intrinsics.h"
#include "core/status.h"

namespace fr::recon {

struct PyramidLevel {
  CameraIntrinsics intrinsics;
  cv::Mat vertex;          // CV_32FC3, camera frame, metres; z == 0 marks an invalid pixel
  cv::Mat normal;          // CV_32FC3, unit, facing the camera; zero where undefined
  cv::Mat intensity;       // CV_32FC1, BT.601 luma in [0, 1]
  cv::Mat grad_x, grad_y;  // CV_32FC1, d intensity / d pixel (Sobel / 8)
};

struct FramePyramid {
  std::vector<PyramidLevel> levels;
};

inline constexpr float kBilateralReferenceDepthM = 2.0f;
inline constexpr float kBilateralReferenceFocalPx = 525.0f;

struct FramePyramidOptions {
  // At most four: the 80x60 level of a 640x480 frame lets the tracker converge from a first
  // guess several centimetres and degrees off (a Kinect kitchen at 2.5 frames/s;
  // docs/reconstruction.md, "A fourth pyramid level").
  int levels = 4;
  // A coarser level is built only while it is at least this wide: 40x30 of a 320x240 frame
  // tracked worse than stopping at 80x60 (docs/reconstruction.md), too few pixels for normals.
  int min_level_width_px = 80;
  // Depths beyond this are treated as invalid (Kinect-class noise grows with z², and far
  // surfels would dominate the map with poorly measured geometry).
  float max_depth_m = 4.0f;
  // 2×2 depth averaging only merges depths within this of the block's first valid depth, so
  // coarse levels do not invent surfaces across depth edges.
  float downsample_depth_tolerance_m = 0.03f;
  // Neighbours further apart than this fraction of their depth are not a surface (no normal).
  float normal_max_relative_jump = 0.05f;
  // Edge-preserving smoothing of the depth before the vertex and normal maps (KinectFusion's
  // bilateral filter): range σ in metres (0 = off), spatial σ and radius in pixels. A
  // structured-light sensor's per-pixel noise and disparity steps otherwise turn flat surfaces
  // into staircases whose normals do not match the map's.
  //
  // A structured-light or stereo sensor measures disparity d = f·b / z, so its noise and its
  // quantisation are uniform in d: in depth they grow as z² / f. With
  // `bilateral_range_follows_disparity` the filter therefore runs on inverse depth, and the range
  // σ below is the one at the reference depth and focal length (kBilateralReferenceDepthM,
  // kBilateralReferenceFocalPx): σ_z(z) = σ · (z / 2 m)² · (525 px / f). Off, the same σ holds at
  // every depth and focal length — which left a 320x240 capture's 2.5-7.8 cm disparity steps
  // unsmoothed (docs/reconstruction.md, "The pre-filter in disparity").
  float bilateral_sigma_depth_m = 0.06f;  // docs/reconstruction.md: chosen on the whole table
  bool bilateral_range_follows_disparity = true;
  float bilateral_sigma_space_px = 4.5f;
  int bilateral_radius_px = 2;
  Status Validate() const;
};

// `depth_m` CV_32FC1 (0 = invalid), `rgb` CV_8UC3 (may be empty: intensity 0).
FramePyramid BuildFramePyramid(const cv::Mat& depth_m, const cv::Mat& rgb,
                               const CameraIntrinsics& intrinsics,
                               const FramePyramidOptions& options = {});

// Normals by central differences of the vertex map (cross product of the horizontal and
// vertical tangents), oriented towards the camera. Border and invalid pixels get zero.
void ComputeNormalMap(const cv::Mat& vertex, float max_relative_jump, cv::Mat* normal);

// Intensity gradients (Sobel, scaled to intensity per pixel).
void ComputeGradients(const cv::Mat& intensity, cv::Mat* grad_x, cv::Mat* grad_y);

CameraIntrinsics HalveIntrinsics(const CameraIntrinsics& k);

}  // namespace fr::recon
