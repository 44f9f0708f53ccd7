// Factories of the concrete codecs (one translation unit each, so that PCL's and Draco's heavy
// headers stay out of everything else).
#pragma once

#include <memory>

#include "codec/region_codec.h"

namespace fr::codec::internal {

std::unique_ptr<RegionCodec> MakeRawCodec();
std::unique_ptr<RegionCodec> MakeDracoCodec(const CodecOptions& options);
StatusOr<std::unique_ptr<RegionCodec>> MakePclOctreeCodec(const CodecOptions& options);

// Bounding box extent (largest side) and minimum corner of `cloud`.
void BoundingBox(const PointCloud& cloud, Eigen::Vector3f* lo, float* extent);

}  // namespace fr::codec::internal
