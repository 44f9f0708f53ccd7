// CaptureSpacing: how far apart a depth camera's samples are. A pixel at depth z along the
// optical axis spans z / f metres (f its focal length in pixels: PinholeProjection::PixelSizeAt),
// so a point p the camera captured stands for a patch (p − origin) · axis / f metres across —
// a linear function of p, carried with the points (proto::RegionChunk) so that the client sizes
// each raw sample's splat by the surface it stands for, from any viewpoint (docs/rendering.md).
#pragma once

#include <Eigen/Geometry>

namespace fr {

struct CaptureSpacing {
  Eigen::Vector3f origin_m = Eigen::Vector3f::Zero();  // the camera's centre
  Eigen::Vector3f axis_per_px =
      Eigen::Vector3f::Zero();  // optical axis / focal length (px); 0: none

  bool valid() const { return axis_per_px.squaredNorm() > 0.0f; }
  // Metres between neighbouring samples around `p` (same frame as origin_m).
  float SpacingM(const Eigen::Vector3f& p) const { return (p - origin_m).dot(axis_per_px); }

  // A camera at `T_world_camera` (camera convention: z forward) with one sample per pixel of
  // focal length `focal_px` (one sample every s pixels: pass focal_px / s).
  static CaptureSpacing Of(const Eigen::Isometry3f& T_world_camera, float focal_px) {
    CaptureSpacing s;
    s.origin_m = T_world_camera.translation();
    s.axis_per_px = T_world_camera.linear().col(2).normalized() / focal_px;
    return s;
  }
};

}  // namespace fr
