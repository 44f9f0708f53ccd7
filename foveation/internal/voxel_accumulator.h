// VoxelAccumulator: a flat open-addressing hash grid that reduces points to one centroid per
// occupied voxel (mean position, mean colour, renormalised mean normal, mean radius).
//
// Why not PCL's VoxelGrid: it copies the cloud into pcl::PointXYZRGB, sorts index pairs and
// allocates per call; this runs on index lists into our own SoA cloud, reuses its storage frame
// after frame, and can be split over two threads with a cheap merge. bench/foveation_bench
// (BM_SampleF2 vs BM_PclVoxelGridFarLeaf) shows the ratio on a real 640x480 frame.
//
// Keys are voxel coordinates relative to an origin, 21 bits per axis; the caller picks a voxel
// size that keeps the region within 2^21 voxels per axis.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "core/point_cloud.h"

namespace fr::foveation::internal {

class VoxelAccumulator {
 public:
  // Empties the grid and prepares for up to `expected_points` insertions with voxel `size_m`
  // and grid `origin_m`. Keeps capacity across calls.
  void Reset(double size_m, const Eigen::Vector3f& origin_m, std::size_t expected_points,
             bool with_normals, bool with_radii);

  // Adds point `i` of `cloud`.
  void Add(const PointCloud& cloud, std::uint32_t i);

  // Folds `other` (same size, origin and attributes) into this grid; voxels new to this grid are
  // appended in `other`'s order, so results are deterministic for a fixed split.
  void Merge(const VoxelAccumulator& other);

  // Appends one point per occupied voxel to `out`, in first-insertion order.
  void Emit(PointCloud* out) const;

  std::size_t occupied() const { return keys_.size(); }

 private:
  std::uint64_t KeyOf(const Eigen::Vector3f& p) const;
  std::uint32_t FindOrInsert(std::uint64_t key);

  float inv_size_ = 1.0f;
  Eigen::Vector3f origin_ = Eigen::Vector3f::Zero();
  bool with_normals_ = false, with_radii_ = false;
  // Open-addressing table: slot -> dense index + 1 (0 = empty).
  std::vector<std::uint32_t> slots_;
  std::uint64_t mask_ = 0;
  // Dense voxel records in insertion order.
  std::vector<std::uint64_t> keys_;
  std::vector<std::uint32_t> slot_of_;  // to clear only the slots in use
  std::vector<Eigen::Vector3d> sum_position_;
  std::vector<std::array<std::uint32_t, 3>> sum_colour_;
  std::vector<Eigen::Vector3f> sum_normal_;
  std::vector<float> sum_radius_;
  std::vector<std::uint32_t> count_;
  std::uint64_t last_key_ = ~0ull;
  std::uint32_t last_index_ = ~0u;
};

}  // namespace fr::foveation::internal
