// Draco point-cloud coding of one region. Positions use explicit quantisation over the region's
// bounding box (origin = min corner, range = largest side), so the step is exactly
// range / (2^bits - 1) and the reconstruction error at most half of it per axis. An empty region
// is an empty payload (Draco cannot code zero points). Draco's kd-tree coder reorders points.
#include <cstring>
#include <new>
#include <stdexcept>

#include <draco/compression/decode.h>
#include <draco/compression/encode.h>
#include <draco/point_cloud/point_cloud_builder.h>

#include "codec/internal/codecs.h"

namespace fr::codec::internal {
namespace {

constexpr int kNormalBits = 8;
constexpr int kRadiusBits = 10;

// Reads Draco's varint (LEB128, at most 5 bytes for 32 bits).
bool ReadVarint(const std::uint8_t* data, std::size_t size, std::size_t* pos, std::uint32_t* out) {
  std::uint64_t value = 0;
  for (int shift = 0; shift < 35; shift += 7) {
    if (*pos >= size) return false;
    const std::uint8_t b = data[(*pos)++];
    value |= static_cast<std::uint64_t>(b & 0x7f) << shift;
    if ((b & 0x80) == 0) {
      if (value > 0xffffffffull) return false;
      *out = static_cast<std::uint32_t>(value);
      return true;
    }
  }
  return false;
}

}  // namespace

// Draco's point-cloud decoders size their attribute buffers from counts in the payload, so
// those counts are checked here before Draco sees the bytes. The layout (Draco bitstream 2.x,
// draco/compression/point_cloud/point_cloud_decoder.cc and attributes/attributes_decoder.cc):
//   "DRACO" | u8 major | u8 minor | u8 geometry type (0 = point cloud) | u8 method (0
//   sequential, 1 kd-tree) | u16 flags (0x8000 = metadata) | i32 point count |
//   u8 attribute-decoder count | varint attribute count | per attribute: u8 type, u8 data type,
//   u8 components, u8 normalized, varint unique id | ...
// Only what this codec writes is accepted: version 2, no metadata, one attribute decoder, at
// most four attributes (position, colour, normal, generic radius) of at most three components
// of at most four bytes, and a point count equal to the chunk's and within the limit.
Status CheckDracoHeader(const std::uint8_t* data, std::size_t size, const DecodeLimits& limits) {
  constexpr std::size_t kFixed = 5 + 1 + 1 + 1 + 1 + 2 + 4 + 1;
  if (size < kFixed)
    return MalformedError("draco payload: " + std::to_string(size) + " bytes, header needs " +
                          std::to_string(kFixed));
  if (std::memcmp(data, "DRACO", 5) != 0) return MalformedError("draco payload: bad magic");
  if (data[5] != 2) {
    return UnsupportedVersionError("draco payload: bitstream version " + std::to_string(data[5]) +
                                   "." + std::to_string(data[6]) + " (2.x expected)");
  }
  if (data[7] != 0) return MalformedError("draco payload: not a point cloud");
  if (data[8] > 1)
    return MalformedError("draco payload: unknown method " + std::to_string(data[8]));
  std::uint16_t flags;
  std::memcpy(&flags, data + 9, 2);
  if (flags != 0) return MalformedError("draco payload: unexpected flags " + std::to_string(flags));
  std::int32_t points;
  std::memcpy(&points, data + 11, 4);
  if (points < 0) return MalformedError("draco payload: negative point count");
  const auto n = static_cast<std::uint32_t>(points);
  if (n > limits.max_points) {
    return ResourceExhaustedError("draco payload: " + std::to_string(n) + " points exceeds the " +
                                  std::to_string(limits.max_points) + " limit");
  }
  if (limits.declared_points != 0 && n != limits.declared_points) {
    return MalformedError("draco payload: " + std::to_string(n) + " points, the chunk declared " +
                          std::to_string(limits.declared_points));
  }
  if (limits.max_points_per_byte > 0 &&
      n / limits.max_points_per_byte > static_cast<std::uint64_t>(size)) {
    return ResourceExhaustedError("draco payload: " + std::to_string(n) + " points in " +
                                  std::to_string(size) + " bytes, denser than " +
                                  std::to_string(limits.max_points_per_byte) +
                                  " points a byte: no real cloud is (a decompression bomb)");
  }
  if (data[15] != 1) {
    return MalformedError("draco payload: " + std::to_string(data[15]) +
                          " attribute decoders (1 expected)");
  }
  std::size_t pos = 16;
  std::uint32_t attributes = 0;
  if (!ReadVarint(data, size, &pos, &attributes))
    return MalformedError("draco payload: truncated attribute count");
  if (attributes < 2 || attributes > 4) {
    return MalformedError("draco payload: " + std::to_string(attributes) +
                          " attributes (2..4 expected)");
  }
  for (std::uint32_t a = 0; a < attributes; ++a) {
    if (pos + 4 > size) return MalformedError("draco payload: truncated attribute descriptor");
    const std::uint8_t type = data[pos], data_type = data[pos + 1], components = data[pos + 2];
    pos += 4;
    std::uint32_t unique_id;
    if (!ReadVarint(data, size, &pos, &unique_id))
      return MalformedError("draco payload: truncated attribute id");
    // Exactly the attributes Encode() writes: float32 xyz positions and normals, uint8 RGB,
    // one float32 radius. (Other types reach Draco conversions that are undefined for
    // arbitrary bytes, e.g. bool values other than 0 and 1.)
    const bool ok = (type == draco::GeometryAttribute::POSITION && data_type == draco::DT_FLOAT32 &&
                     components == 3) ||
                    (type == draco::GeometryAttribute::NORMAL && data_type == draco::DT_FLOAT32 &&
                     components == 3) ||
                    (type == draco::GeometryAttribute::COLOR && data_type == draco::DT_UINT8 &&
                     components == 3) ||
                    (type == draco::GeometryAttribute::GENERIC && data_type == draco::DT_FLOAT32 &&
                     components == 1);
    if (!ok) {
      return MalformedError("draco payload: attribute " + std::to_string(a) + " (type " +
                            std::to_string(type) + ", data type " + std::to_string(data_type) +
                            ", " + std::to_string(components) +
                            " components) is not one this "
                            "codec writes");
    }
  }
  return Status::Ok();
}

namespace {

class DracoCodec final : public RegionCodec {
 public:
  explicit DracoCodec(const CodecOptions& options) : options_(options) {}
  CodecId id() const override { return CodecId::kDraco; }

  Status Encode(const PointCloud& cloud, double voxel_m, std::vector<std::uint8_t>* out,
                Quantisation* used) override {
    if (!cloud.IsConsistent()) return InvalidArgumentError("draco codec: inconsistent cloud");
    out->clear();
    Eigen::Vector3f lo;
    float extent;
    BoundingBox(cloud, &lo, &extent);
    const Quantisation q = ChoosePositionBits(extent, voxel_m, options_);
    if (used != nullptr) *used = q;
    if (cloud.empty()) return Status::Ok();
    const int n = static_cast<int>(cloud.size());
    draco::PointCloudBuilder builder;
    builder.Start(n);
    const int pos = builder.AddAttribute(draco::GeometryAttribute::POSITION, 3, draco::DT_FLOAT32);
    builder.SetAttributeValuesForAllPoints(pos, cloud.positions.data(), sizeof(Eigen::Vector3f));
    const int col = builder.AddAttribute(draco::GeometryAttribute::COLOR, 3, draco::DT_UINT8);
    builder.SetAttributeValuesForAllPoints(col, cloud.colours_rgb.data(), sizeof(Rgb8));
    const bool normals = options_.encode_normals && cloud.has_normals();
    if (normals) {
      const int nor = builder.AddAttribute(draco::GeometryAttribute::NORMAL, 3, draco::DT_FLOAT32);
      builder.SetAttributeValuesForAllPoints(nor, cloud.normals.data(), sizeof(Eigen::Vector3f));
    }
    if (cloud.has_radii()) {
      const int rad = builder.AddAttribute(draco::GeometryAttribute::GENERIC, 1, draco::DT_FLOAT32);
      builder.SetAttributeValuesForAllPoints(rad, cloud.radii_m.data(), sizeof(float));
    }
    std::unique_ptr<draco::PointCloud> pc = builder.Finalize(false);
    if (!pc) return InternalError("draco codec: building the point cloud failed");
    draco::Encoder encoder;
    encoder.SetSpeedOptions(options_.draco_speed, options_.draco_speed);
    // A degenerate box (one point, or all points equal) still needs a positive range.
    const float range = extent > 0.0f ? extent : 1e-6f;
    encoder.SetAttributeExplicitQuantization(draco::GeometryAttribute::POSITION, q.position_bits, 3,
                                             lo.data(), range);
    if (normals) encoder.SetAttributeQuantization(draco::GeometryAttribute::NORMAL, kNormalBits);
    if (cloud.has_radii()) {
      encoder.SetAttributeQuantization(draco::GeometryAttribute::GENERIC, kRadiusBits);
    }
    draco::EncoderBuffer buffer;
    const draco::Status s = encoder.EncodePointCloudToBuffer(*pc, &buffer);
    if (!s.ok()) return InternalError(std::string("draco encode failed: ") + s.error_msg());
    out->assign(buffer.data(), buffer.data() + buffer.size());
    return Status::Ok();
  }

  Status Decode(const std::uint8_t* data, std::size_t size, const DecodeLimits& limits,
                PointCloud* out) override {
    out->clear();
    if (size == 0) {
      if (limits.declared_points != 0) {
        return MalformedError("draco payload: empty, the chunk declared " +
                              std::to_string(limits.declared_points) + " points");
      }
      return Status::Ok();
    }
    FR_RETURN_IF_ERROR(CheckDracoHeader(data, size, limits));
    draco::DecoderBuffer buffer;
    buffer.Init(reinterpret_cast<const char*>(data), size);
    std::unique_ptr<draco::PointCloud> pc;
    try {
      draco::Decoder decoder;
      auto decoded = decoder.DecodePointCloudFromBuffer(&buffer);
      if (!decoded.ok()) {
        return MalformedError(std::string("draco payload: ") + decoded.status().error_msg());
      }
      pc = std::move(decoded).value();
    } catch (const std::bad_alloc&) {
      return ResourceExhaustedError("draco payload: out of memory while decoding " +
                                    std::to_string(size) + " bytes");
    } catch (const std::length_error&) {
      return ResourceExhaustedError("draco payload: a buffer size out of range");
    }
    const std::uint32_t n = pc->num_points();
    if (n > limits.max_points) {
      return ResourceExhaustedError("draco payload: " + std::to_string(n) + " points exceeds the " +
                                    std::to_string(limits.max_points) + " limit");
    }
    const draco::PointAttribute* pos = pc->GetNamedAttribute(draco::GeometryAttribute::POSITION);
    const draco::PointAttribute* col = pc->GetNamedAttribute(draco::GeometryAttribute::COLOR);
    if (pos == nullptr || pos->num_components() != 3 || col == nullptr ||
        col->num_components() != 3) {
      return MalformedError("draco payload: needs 3-component POSITION and COLOR attributes");
    }
    const draco::PointAttribute* nor = pc->GetNamedAttribute(draco::GeometryAttribute::NORMAL);
    const draco::PointAttribute* rad = pc->GetNamedAttribute(draco::GeometryAttribute::GENERIC);
    out->positions.resize(n);
    out->colours_rgb.resize(n);
    if (nor != nullptr && nor->num_components() == 3) out->normals.resize(n);
    if (rad != nullptr && rad->num_components() == 1) out->radii_m.resize(n);
    for (std::uint32_t i = 0; i < n; ++i) {
      const draco::PointIndex pi(i);
      if (!pos->ConvertValue<float, 3>(pos->mapped_index(pi), out->positions[i].data()) ||
          !col->ConvertValue<std::uint8_t, 3>(col->mapped_index(pi), out->colours_rgb[i].data())) {
        out->clear();
        return MalformedError("draco payload: attribute value " + std::to_string(i) +
                              " cannot be read");
      }
      if (out->has_normals())
        nor->ConvertValue<float, 3>(nor->mapped_index(pi), out->normals[i].data());
      if (out->has_radii()) rad->ConvertValue<float, 1>(rad->mapped_index(pi), &out->radii_m[i]);
    }
    if (Status s = CheckFinite(*out, "draco"); !s.ok()) {
      out->clear();
      return s;
    }
    return Status::Ok();
  }

 private:
  CodecOptions options_;
};

}  // namespace

std::unique_ptr<RegionCodec> MakeDracoCodec(const CodecOptions& options) {
  return std::make_unique<DracoCodec>(options);
}

}  // namespace fr::codec::internal
