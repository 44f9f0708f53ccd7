#include "foveation/voxel_grid.h"

#include <cmath>
#include <string>

#include "foveation/internal/voxel_accumulator.h"

namespace fr::foveation {

Status VoxelGridDownsample(const PointCloud& in, double voxel_m, PointCloud* out) {
  out->clear();
  if (!(voxel_m > 0.0) || !std::isfinite(voxel_m))
    return InvalidArgumentError("voxel grid: voxel size must be > 0, got " +
                                std::to_string(voxel_m));
  if (in.empty()) return Status::Ok();
  Eigen::Vector3f lo = in.positions.front(), hi = lo;
  for (const auto& p : in.positions) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  // The grid's origin on a multiple of the voxel: cells are world-aligned.
  Eigen::Vector3f origin;
  for (int a = 0; a < 3; ++a) {
    origin[a] = static_cast<float>(std::floor(lo[a] / voxel_m) * voxel_m);
    if ((hi[a] - origin[a]) / voxel_m >= double(1 << 21) - 1) {
      return InvalidArgumentError("voxel grid: the cloud spans more than 2^21 voxels of " +
                                  std::to_string(voxel_m) + " m");
    }
  }
  internal::VoxelAccumulator grid;
  grid.Reset(voxel_m, origin, in.size(), in.has_normals(), in.has_radii());
  for (std::uint32_t i = 0; i < in.size(); ++i) grid.Add(in, i);
  grid.Emit(out);
  return Status::Ok();
}

}  // namespace fr::foveation
