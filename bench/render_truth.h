// The truth a rendered view is measured against: what each eye would see, at the render's own
// resolution, of the surface the streamed points were sampled from — its colour, and its depth
// along the eye's axis (0 where there is nothing to show). docs/rendering.md.
//
//  * RayCastTruth: the synthetic room ray cast from every eye (exact geometry and texture),
//    kept only where the capturing camera saw the surface (MaskByCaptureVisibility): a surface
//    the camera never saw is not the renderer's to show.
//  * DepthMeshTruth: a recorded frame's depth image as a triangle mesh — two triangles per 2×2
//    pixels, cut where neighbouring depths differ by more than a fraction of the nearer — drawn
//    from every eye with a depth buffer: the continuous surface the samples came from. It covers
//    only what the camera saw, by construction.
//
// No GL: the truth must not share the renderer's code. No I/O.
#pragma once

#include <optional>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "core/camera_intrinsics.h"
#include "remote_server/sources/rgbd_frame.h"
#include "remote_server/sources/synthetic_scene.h"
#include "user_client/render/point_renderer.h"

namespace fr::bench {

struct TruthImage {
  cv::Mat rgb;      // CV_8UC3, RGB, top row first; black where depth_m is 0
  cv::Mat depth_m;  // CV_32FC1, depth along the eye's optical axis; 0 = nothing to show
  std::size_t covered_px() const;
};

// The synthetic scene at time `t_s` seen by every eye of a view `width` x `height`.
TruthImage RayCastTruth(const SyntheticScene& scene, double t_s,
                        const std::vector<gl::EyeView>& eyes, int width, int height);

// The camera that captured a frame, and what it measured.
struct CaptureVisibility {
  Eigen::Isometry3f T_world_camera = Eigen::Isometry3f::Identity();
  CameraIntrinsics intrinsics;
  cv::Mat exact_depth_m;     // CV_32FC1: the surface's true depth at each pixel (0 = none)
  cv::Mat measured_depth_m;  // CV_32FC1: what the sensor delivered (0 = invalid); may be empty
  // A truth pixel is seen when one of the 2×2 capture pixels around its projection has true
  // depth within relative_tolerance·z + absolute_tolerance_m of it and a valid measurement.
  double relative_tolerance = 0.02;
  double absolute_tolerance_m = 0.01;
};

// Clears (depth 0, black) every pixel of `truth` whose surface point the capture did not see.
void MaskByCaptureVisibility(const std::vector<gl::EyeView>& eyes, const CaptureVisibility& capture,
                             TruthImage* truth);

struct DepthMeshOptions {
  // A triangle is kept when its three depths differ by at most this fraction of the nearest
  // (a depth discontinuity, not a surface, beyond it).
  double max_relative_step = 0.03;
  double near_m = 0.05;  // triangles with a vertex nearer than this to an eye are not drawn
};

// `frame`'s depth (world frame by its pose; camera frame without one) as a mesh, seen by every
// eye. The frame must be valid (depth and colour of the intrinsics' size).
TruthImage DepthMeshTruth(const RgbdFrame& frame, const std::vector<gl::EyeView>& eyes, int width,
                          int height, const DepthMeshOptions& options = {});

// Each pixel's angle from `gaze_direction` (world frame, unit) along the ray from its eye,
// degrees (CV_32FC1).
cv::Mat EccentricityImage(const std::vector<gl::EyeView>& eyes, int width, int height,
                          const Eigen::Vector3f& gaze_direction);

}  // namespace fr::bench
