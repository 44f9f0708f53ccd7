// One centroid per occupied cell of a world-aligned voxel grid (mean position, colour, normal,
// radius): the cells are [k·v, (k+1)·v) on every axis, whatever part of the world the cloud
// covers, so two clouds of the same region share their cells. Used where samplings must agree
// across frames and clients (delta map streaming's block levels, docs/delta_streaming.md).
#pragma once

#include "core/point_cloud.h"
#include "core/status.h"

namespace fr::foveation {

// `out` is overwritten. Fails when `voxel_m` is not positive or the cloud spans more than 2^21
// voxels on an axis.
Status VoxelGridDownsample(const PointCloud& in, double voxel_m, PointCloud* out);

}  // namespace fr::foveation
