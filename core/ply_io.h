// Binary little-endian PLY for point clouds: x y z (float), optional nx ny nz (float), red green
// blue (uchar), optional radius (float). The only file I/O in core: both programs write clouds.
#pragma once

#include <string>

#include "core/point_cloud.h"
#include "core/status.h"

namespace fr {

Status WritePly(const std::string& path, const PointCloud& cloud);
// Reads files written by WritePly (and other binary little-endian PLYs with the same
// properties); errors name the file and the header line or vertex at fault.
StatusOr<PointCloud> ReadPly(const std::string& path);

}  // namespace fr
