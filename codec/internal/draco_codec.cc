// Draco point-cloud coding of one region. Positions use explicit quantisation over the region's
// bounding box (origin = min corner, range = largest side), so the step is exactly
// range / (2^bits - 1) and the reconstruction error at most half of it per axis. An empty region
// is an empty payload (Draco cannot code zero points). Draco's kd-tree coder reorders points.
#include <cstring>

#include <draco/compression/decode.h>
#include <draco/compression/encode.h>
#include <draco/point_cloud/point_cloud_builder.h>

#include "codec/internal/codecs.h"

namespace fr::codec::internal {
namespace {

constexpr int kNormalBits = 8;
constexpr int kRadiusBits = 10;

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
    if (size == 0) return Status::Ok();
    if (size < 5 || std::memcmp(data, "DRACO", 5) != 0) {
      return MalformedError("draco payload: bad magic (" + std::to_string(size) + " bytes)");
    }
    draco::DecoderBuffer buffer;
    buffer.Init(reinterpret_cast<const char*>(data), size);
    const auto type = draco::Decoder::GetEncodedGeometryType(&buffer);
    if (!type.ok() || type.value() != draco::POINT_CLOUD) {
      return MalformedError("draco payload: not a point cloud");
    }
    draco::Decoder decoder;
    auto decoded = decoder.DecodePointCloudFromBuffer(&buffer);
    if (!decoded.ok()) {
      return MalformedError(std::string("draco payload: ") + decoded.status().error_msg());
    }
    const std::unique_ptr<draco::PointCloud> pc = std::move(decoded).value();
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
