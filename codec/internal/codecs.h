// Factories of the concrete codecs (one translation unit each, so that PCL's and Draco's heavy
// headers stay out of everything else).
#pragma once

#include <memory>

#include "codec/region_codec.h"

namespace fr::codec::internal {

std::unique_ptr<RegionCodec> MakeRawCodec();
std::unique_ptr<RegionCodec> MakeDracoCodec(const CodecOptions& options);
StatusOr<std::unique_ptr<RegionCodec>> MakePclOctreeCodec(const CodecOptions& options);

// The point count and attribute layout of a Draco payload checked before decoding (see
// draco_codec.cc for the layout); exposed for the tests that craft headers.
Status CheckDracoHeader(const std::uint8_t* data, std::size_t size, const DecodeLimits& limits);

// The octree codec's own framing (magic, count, CRC, PCL's tag), checked before PCL decodes.
// PCL's decoder itself trusts its input (fuzzing it found a division by zero in
// pcl::StaticRangeCoder): decode octree payloads from trusted peers only.
Status CheckOctreeFraming(const std::uint8_t* data, std::size_t size, const DecodeLimits& limits);

// Bounding box extent (largest side) and minimum corner of `cloud`.
void BoundingBox(const PointCloud& cloud, Eigen::Vector3f* lo, float* extent);

}  // namespace fr::codec::internal
