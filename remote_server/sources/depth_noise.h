// DepthNoiseModel: what a structured-light sensor (Kinect v1 / PrimeSense / Xtion) does to exact
// depth, so that the synthetic room can stand in for a real capture.
//
// Per pixel, with z the exact depth and θ the angle between the surface normal and the ray:
//  1. missing depth at the far side of a depth discontinuity (the projector's shadow and mixed
//     pixels) and beyond the grazing angle θ_max;
//  2. lateral noise: the depth is taken from a pixel displaced by N(0, σ_L²) in u and v,
//     σ_L = 0.8 + 0.035·θ / (π/2 − θ) px;
//  3. axial noise: σ_z = 0.0012 + 0.0019·(z − 0.4)² + 0.0001/√z · θ²/(π/2 − θ)² m in all
//     (both from Nguyen, Izadi & Lovell, "Modeling Kinect sensor noise for improved 3D
//     reconstruction and tracking", 3DIMPVT 2012, measured on quantised captures): Gaussian
//     noise of variance σ_z² − q²/12 before the quantisation of step 4 adds its q²/12;
//  4. quantisation in disparity, as the sensor measures it: d = f·b / z rounded to 1/8 pixel
//     (b the projector–camera baseline), z = f·b / d — steps q = z² / (8·f·b) that grow with z²;
//  5. nothing nearer than the minimum range.
// Deterministic for (seed, frame): the same frame always gets the same noise. Each pixel's draws
// come from a counter-based generator keyed by (seed, frame, pixel), so a pixel's noise depends
// on no other pixel and rows can be made on any number of threads with the same result.
#pragma once

#include <cstdint>

#include <opencv2/core.hpp>

#include "core/camera_intrinsics.h"
#include "core/status.h"

namespace fr {

struct DepthNoiseOptions {
  double baseline_m = 0.075;        // Kinect v1 projector–IR camera baseline
  double disparity_steps_px = 8.0;  // 1/8-pixel disparity resolution
  double grazing_limit_deg = 80.0;  // beyond: no depth
  double min_range_m = 0.4;
  // A depth jump larger than this (+ 4 % of z) between neighbours is a discontinuity.
  double edge_jump_m = 0.05;
  Status Validate() const;
};

// Exact depth (CV_32FC1, metres, 0 = none) to a noisy capture of it.
cv::Mat ApplyStructuredLightNoise(const cv::Mat& depth_m, const CameraIntrinsics& k,
                                  const DepthNoiseOptions& options, std::uint64_t seed,
                                  std::int64_t frame);

// Rows [row_begin, row_end) of the same capture, written into `out` (CV_32FC1, the size of
// `depth_m`, made by the caller); other rows of `out` are left alone. Calls on disjoint row
// ranges may run concurrently.
void ApplyStructuredLightNoiseToRows(const cv::Mat& depth_m, const CameraIntrinsics& k,
                                     const DepthNoiseOptions& options, std::uint64_t seed,
                                     std::int64_t frame, int row_begin, int row_end, cv::Mat* out);

}  // namespace fr
