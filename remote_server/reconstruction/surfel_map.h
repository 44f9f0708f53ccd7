// SurfelMap: the global model of ElasticFusion-style fusion (Keller et al. 2013; Whelan et al.
// 2015/16; thesis §3.2), on the CPU.
//
// Per frame (Fuse):
//   1. every surfel is projected into the frame at its pose: the index map (one surfel per
//      pixel, the nearest), so that each surfel is associated with at most one measurement;
//   2. a measurement fuses into the surfel at its pixel when depth and normal agree (weighted
//      average of position, normal, colour; confidence += the measurement's weight α, which
//      falls off from the image centre, α = exp(-γ²/2σ²));
//   3. an unmatched measurement becomes a new surfel unless an existing surfel's disc already
//      covers that pixel at that depth (that keeps a surface seen twice to one layer);
//   4. clean-up: surfels that never reached the stable confidence within `unstable_window`
//      frames of their creation are removed.
// Memory is bounded by `max_surfels`: when new surfels would exceed it, the unstable surfels
// seen longest ago are evicted first; stable surfels are never evicted, and when only stable
// ones remain the excess new surfels are not added (the map stops growing, it never loses
// confirmed geometry).
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "core/camera_intrinsics.h"
#include "core/parallel_executor.h"
#include "core/point_cloud.h"
#include "core/status.h"
#include "remote_server/reconstruction/frame_pyramid.h"

namespace fr::recon {

struct Surfel {
  Eigen::Vector3f position;  // world, metres
  Eigen::Vector3f normal;    // world, unit
  Rgb8 colour;
  float confidence;          // accumulated measurement weight
  float radius;              // metres
  std::int32_t init_time;    // frame of creation
  std::int32_t last_update;  // frame of the last fused measurement
};

struct SurfelMapOptions {
  float stable_confidence = 10.0f;  // ElasticFusion's default confidence threshold
  int unstable_window = 30;         // frames an unstable surfel may stay unconfirmed
  std::size_t max_surfels = 4'000'000;
  // Association: depth difference along the ray (absolute + relative part) and normal angle.
  float association_depth_m = 0.02f;
  float association_depth_relative = 0.02f;
  float association_normal_deg = 30.0f;
  float weight_sigma = 0.6f;  // σ of the radial confidence weight (normalised image radius)
  // A measurement fuses fully only if its radius is at most this factor of the surfel's
  // (ElasticFusion: finer measurements refine, coarser ones only add confidence).
  float radius_update_factor = 1.5f;
  // Surfaces seen nearly edge-on are unreliable: the cosine of the viewing angle is clamped.
  float min_view_cosine = 0.26f;
  // Surfels within this depth of each other along a ray are one surface when rendering the
  // index map and the prediction: the more confident one is used.
  float layer_band_m = 0.01f;
  Status Validate() const;
};

// A rendering of the map from one pose: what the tracker aligns the next frame against.
struct ModelPrediction {
  CameraIntrinsics intrinsics;
  cv::Mat vertex;     // CV_32FC3, camera frame of the prediction pose, z == 0 invalid
  cv::Mat normal;     // CV_32FC3, camera frame
  cv::Mat intensity;  // CV_32FC1, luma of the surfel colours
  cv::Mat index;      // CV_32SC1, surfel index or -1
};

struct FuseStats {
  std::size_t fused = 0, added = 0, removed = 0, evicted = 0, rejected_full = 0;
};

class SurfelMap {
 public:
  explicit SurfelMap(const SurfelMapOptions& options = {}, ParallelExecutor* pool = nullptr);

  // `frame` is level 0 of the frame's pyramid, `rgb` its colour image (CV_8UC3, RGB; may be
  // empty), `T_world_camera` its pose, `time` its frame number (monotonic).
  FuseStats Fuse(const PyramidLevel& frame, const cv::Mat& rgb,
                 const Eigen::Isometry3f& T_world_camera, std::int32_t time);

  // Renders the map at `T_world_camera`: each surfel splats a square of its projected radius
  // (at most `max_splat_px` pixels half-width) into a depth-tested buffer.
  void Predict(const Eigen::Isometry3f& T_world_camera, const CameraIntrinsics& intrinsics,
               bool stable_only, int max_splat_px, ModelPrediction* out) const;

  // The map as a point cloud (positions, colours, normals, radii), stable surfels only or all.
  PointCloud ExtractCloud(bool stable_only) const;

  const std::vector<Surfel>& surfels() const { return surfels_; }
  std::size_t size() const { return surfels_.size(); }
  std::size_t stable_count() const;
  bool IsStable(const Surfel& s) const { return s.confidence >= options_.stable_confidence; }
  // Bytes held by the surfel array (capacity included).
  std::size_t memory_bytes() const { return surfels_.capacity() * sizeof(Surfel); }
  const SurfelMapOptions& options() const { return options_; }
  void Clear() { surfels_.clear(); }

 private:
  void ProjectIndex(const Eigen::Isometry3f& T_camera_world, const CameraIntrinsics& k,
                    cv::Mat* index, cv::Mat* depth, cv::Mat* footprint) const;
  std::size_t RemoveUnstable(std::int32_t time);
  std::size_t MakeRoom(std::size_t wanted);

  SurfelMapOptions options_;
  ParallelExecutor* pool_;
  std::vector<Surfel> surfels_;
};

}  // namespace fr::recon
