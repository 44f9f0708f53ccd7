#include "codec/region_codec.h"

#include <cmath>

#include "codec/internal/codecs.h"

namespace fr::codec {

const char* CodecIdToString(CodecId id) {
  switch (id) {
    case CodecId::kRaw:
      return "raw";
    case CodecId::kDraco:
      return "draco";
    case CodecId::kPclOctree:
      return "octree";
  }
  return "unknown";
}

StatusOr<CodecId> CodecIdFromString(const std::string& s) {
  if (s == "raw") return CodecId::kRaw;
  if (s == "draco") return CodecId::kDraco;
  if (s == "octree") return CodecId::kPclOctree;
  return InvalidArgumentError("codec must be raw, draco or octree, got '" + s + "'");
}

bool IsKnownCodecId(std::uint8_t id) { return id >= 1 && id <= 3; }

Status CheckFinite(const PointCloud& cloud, const char* codec_name) {
  for (std::size_t i = 0; i < cloud.positions.size(); ++i) {
    if (!cloud.positions[i].allFinite()) {
      return MalformedError(std::string(codec_name) + " payload: position " + std::to_string(i) +
                            " is not finite");
    }
  }
  for (std::size_t i = 0; i < cloud.normals.size(); ++i) {
    if (!cloud.normals[i].allFinite()) {
      return MalformedError(std::string(codec_name) + " payload: normal " + std::to_string(i) +
                            " is not finite");
    }
  }
  for (std::size_t i = 0; i < cloud.radii_m.size(); ++i) {
    if (!std::isfinite(cloud.radii_m[i]) || cloud.radii_m[i] < 0.0f) {
      return MalformedError(std::string(codec_name) + " payload: radius " + std::to_string(i) +
                            " is negative or not finite");
    }
  }
  return Status::Ok();
}

Status CodecOptions::Validate() const {
  if (min_position_bits < 1 || min_position_bits > 30 || max_position_bits < min_position_bits ||
      max_position_bits > 30) {
    return InvalidArgumentError("position bit range must satisfy 1 <= min <= max <= 30, got " +
                                std::to_string(min_position_bits) + ".." +
                                std::to_string(max_position_bits));
  }
  if (position_bits < min_position_bits || position_bits > max_position_bits) {
    return InvalidArgumentError(
        "position_bits must be within [" + std::to_string(min_position_bits) + ", " +
        std::to_string(max_position_bits) + "], got " + std::to_string(position_bits));
  }
  if (!(step_fraction > 0.0) || step_fraction > 4.0) {
    return InvalidArgumentError("step_fraction must be in (0, 4], got " +
                                std::to_string(step_fraction));
  }
  if (draco_speed < 0 || draco_speed > 10) {
    return InvalidArgumentError("draco_speed must be in 0..10, got " + std::to_string(draco_speed));
  }
  return Status::Ok();
}

Quantisation ChoosePositionBits(double extent_m, double voxel_m, const CodecOptions& options) {
  Quantisation q;
  int bits = options.position_bits;
  if (options.foveated_quantisation && voxel_m > 0.0 && extent_m > 0.0) {
    const double target = options.step_fraction * voxel_m;
    bits = static_cast<int>(std::ceil(std::log2(extent_m / target + 1.0)));
  }
  q.position_bits = std::clamp(bits, options.min_position_bits, options.max_position_bits);
  q.step_m = extent_m > 0.0 ? extent_m / (std::ldexp(1.0, q.position_bits) - 1.0) : 0.0;
  return q;
}

StatusOr<std::unique_ptr<RegionCodec>> MakeCodec(CodecId id, const CodecOptions& options) {
  FR_RETURN_IF_ERROR(options.Validate());
  switch (id) {
    case CodecId::kRaw:
      return internal::MakeRawCodec();
    case CodecId::kDraco:
      return internal::MakeDracoCodec(options);
    case CodecId::kPclOctree:
      return internal::MakePclOctreeCodec(options);
  }
  return InvalidArgumentError("unknown codec id " + std::to_string(static_cast<int>(id)));
}

}  // namespace fr::codec
