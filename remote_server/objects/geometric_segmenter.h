// GeometricSegmenter: objects from depth alone (thesis §4.2.2, Eq. 4.1–4.5). For each pixel v
// with normal n and each neighbour v_i (normal n_i) in a square window:
//   concavity  φ_c = min_i { 1 if (n_i − n)·d_i > 0 (convex), else n_i·n },  d_i = (v_i − v)/|v_i −
//   v| depth      φ_d = max_i |(v_i − v)·n|
// A pixel is an edge when φ_c < cos(concave_angle) or φ_d > depth_threshold (relative to depth,
// since Kinect noise grows with depth²). The non-edge pixels are labelled into 8-connected
// components (OpenCV); components under min_area pixels are noise and dropped.
#pragma once

#include "core/status.h"
#include "remote_server/objects/object_types.h"
#include "remote_server/reconstruction/frame_pyramid.h"

namespace fr::objects {

struct GeometricSegmenterOptions {
  int window_radius = 2;  // neighbourhood (2r+1)², sampled every `step` pixels
  int step = 2;
  float concave_angle_deg = 30.0f;      // concave folds sharper than this are edges
  float depth_threshold_m = 0.03f;      // φ_d at 1 m ...
  float depth_threshold_per_m = 0.02f;  // ... plus this much per metre of depth
  bool open_edges = true;               // remove edge specks (3×3 opening)
  int min_area = 400;                   // pixels (640×480); smaller components are noise
  Status Validate() const;
};

class GeometricSegmenter {
 public:
  explicit GeometricSegmenter(const GeometricSegmenterOptions& options = {});
  // `level` holds the frame's vertex and normal maps (camera frame).
  GeometricSegmentation Segment(const recon::PyramidLevel& level) const;
  const GeometricSegmenterOptions& options() const { return options_; }

 private:
  GeometricSegmenterOptions options_;
};

}  // namespace fr::objects
