// Raw layout (little-endian): "FRRW", u8 version (1), u8 flags (1 = normals, 2 = radii),
// u16 reserved, u32 count, then count × (f32 x, y, z), count × (u8 r, g, b),
// [count × (f32 nx, ny, nz)], [count × f32 radius].
#include <cstring>

#include "codec/internal/codecs.h"

namespace fr::codec::internal {
namespace {

constexpr char kMagic[4] = {'F', 'R', 'R', 'W'};
constexpr std::size_t kHeader = 12;

class RawCodec final : public RegionCodec {
 public:
  CodecId id() const override { return CodecId::kRaw; }

  Status Encode(const PointCloud& cloud, double, std::vector<std::uint8_t>* out,
                Quantisation* used) override {
    if (!cloud.IsConsistent()) return InvalidArgumentError("raw codec: inconsistent cloud");
    const std::uint32_t n = static_cast<std::uint32_t>(cloud.size());
    const std::uint8_t flags = (cloud.has_normals() ? 1 : 0) | (cloud.has_radii() ? 2 : 0);
    out->resize(kHeader + n * (12 + 3 + (flags & 1 ? 12 : 0) + (flags & 2 ? 4 : 0)));
    std::uint8_t* p = out->data();
    std::memcpy(p, kMagic, 4);
    p[4] = 1;
    p[5] = flags;
    p[6] = p[7] = 0;
    std::memcpy(p + 8, &n, 4);
    p += kHeader;
    if (used != nullptr) *used = Quantisation{32, 0.0};
    if (n == 0) return Status::Ok();
    std::memcpy(p, cloud.positions.data(), n * 12), p += n * 12;
    std::memcpy(p, cloud.colours_rgb.data(), n * 3), p += n * 3;
    if (flags & 1) std::memcpy(p, cloud.normals.data(), n * 12), p += n * 12;
    if (flags & 2) std::memcpy(p, cloud.radii_m.data(), n * 4);
    return Status::Ok();
  }

  Status Decode(const std::uint8_t* data, std::size_t size, const DecodeLimits& limits,
                PointCloud* out) override {
    if (size < kHeader) {
      return MalformedError("raw payload: " + std::to_string(size) + " bytes, header needs 12");
    }
    if (std::memcmp(data, kMagic, 4) != 0) return MalformedError("raw payload: bad magic");
    if (data[4] != 1) {
      return UnsupportedVersionError("raw payload: version " + std::to_string(data[4]));
    }
    const std::uint8_t flags = data[5];
    if (flags & ~3u) return MalformedError("raw payload: unknown flags " + std::to_string(flags));
    std::uint32_t n;
    std::memcpy(&n, data + 8, 4);
    if (n > limits.max_points) {
      return ResourceExhaustedError("raw payload: " + std::to_string(n) + " points exceeds the " +
                                    std::to_string(limits.max_points) + " limit");
    }
    if (limits.declared_points != 0 && n != limits.declared_points) {
      return MalformedError("raw payload: " + std::to_string(n) + " points, the chunk declared " +
                            std::to_string(limits.declared_points));
    }
    const std::size_t per_point = 15 + (flags & 1 ? 12 : 0) + (flags & 2 ? 4 : 0);
    if (size != kHeader + static_cast<std::size_t>(n) * per_point) {
      return MalformedError("raw payload: " + std::to_string(size) + " bytes for " +
                            std::to_string(n) + " points (expected " +
                            std::to_string(kHeader + static_cast<std::size_t>(n) * per_point) +
                            ")");
    }
    const std::uint8_t* p = data + kHeader;
    out->clear();
    if (n == 0) return Status::Ok();  // (memcpy into an empty vector's null data() is UB)
    out->positions.resize(n);
    out->colours_rgb.resize(n);
    std::memcpy(out->positions.data(), p, n * 12), p += n * 12;
    std::memcpy(out->colours_rgb.data(), p, n * 3), p += n * 3;
    if (flags & 1) {
      out->normals.resize(n);
      std::memcpy(out->normals.data(), p, n * 12), p += n * 12;
    }
    if (flags & 2) {
      out->radii_m.resize(n);
      std::memcpy(out->radii_m.data(), p, n * 4);
    }
    if (Status s = CheckFinite(*out, "raw"); !s.ok()) {
      out->clear();
      return s;
    }
    return Status::Ok();
  }
};

}  // namespace

std::unique_ptr<RegionCodec> MakeRawCodec() { return std::make_unique<RawCodec>(); }

void BoundingBox(const PointCloud& cloud, Eigen::Vector3f* lo, float* extent) {
  if (cloud.empty()) {
    *lo = Eigen::Vector3f::Zero();
    *extent = 0.0f;
    return;
  }
  Eigen::Vector3f a = cloud.positions[0], b = a;
  for (const auto& p : cloud.positions) a = a.cwiseMin(p), b = b.cwiseMax(p);
  *lo = a;
  *extent = (b - a).maxCoeff();
}

}  // namespace fr::codec::internal
