// PCL's octree point-cloud compression, for comparison with Draco (thesis' related work).
// PCL's decoder does not validate its input, so the payload is framed here: "FROC", u32 point
// count, u32 CRC-32 of the PCL stream, then the stream. Corrupt or truncated payloads are caught
// by the CRC and length checks before PCL parses them; a deliberately forged payload with a
// valid CRC is not defended against — use this codec only between trusted peers.
#include "codec/internal/codecs.h"

#include <cstring>

#include <zlib.h>

#ifdef FR_HAVE_PCL
#include <new>
#include <sstream>
#include <stdexcept>

#include <pcl/compression/octree_pointcloud_compression.h>
#include <pcl/point_types.h>
#include <zlib.h>
#endif

namespace fr::codec::internal {

Status CheckOctreeFraming(const std::uint8_t* data, std::size_t size, const DecodeLimits& limits) {
  static constexpr char kFrameMagic[4] = {'F', 'R', 'O', 'C'};
  static constexpr char kTag[] = "<PCL-OCT-COMPRESSED>";
  constexpr std::size_t kFrameHeader = 12, kTagBytes = sizeof(kTag) - 1;
  if (size < kFrameHeader || std::memcmp(data, kFrameMagic, 4) != 0) {
    return MalformedError("octree payload: bad header (" + std::to_string(size) + " bytes)");
  }
  std::uint32_t n, crc;
  std::memcpy(&n, data + 4, 4);
  std::memcpy(&crc, data + 8, 4);
  if (n > limits.max_points) {
    return ResourceExhaustedError("octree payload: " + std::to_string(n) + " points exceeds " +
                                  std::to_string(limits.max_points));
  }
  if (limits.declared_points != 0 && n != limits.declared_points) {
    return MalformedError("octree payload: " + std::to_string(n) + " points, the chunk declared " +
                          std::to_string(limits.declared_points));
  }
  const std::uint32_t actual = static_cast<std::uint32_t>(
      crc32(0L, data + kFrameHeader, static_cast<uInt>(size - kFrameHeader)));
  if (actual != crc) return MalformedError("octree payload: CRC mismatch (corrupt or truncated)");
  if (n == 0) return Status::Ok();
  // PCL scans its stream for this tag and never stops at the end of a stream without one:
  // the stream must open with it.
  if (size - kFrameHeader < kTagBytes || std::memcmp(data + kFrameHeader, kTag, kTagBytes) != 0) {
    return MalformedError("octree payload: the PCL stream does not start with its tag");
  }
  return Status::Ok();
}

#ifdef FR_HAVE_PCL
namespace {

constexpr char kMagic[4] = {'F', 'R', 'O', 'C'};
constexpr std::size_t kHeader = 12;
using Compression = pcl::io::OctreePointCloudCompression<pcl::PointXYZRGBA>;

class PclOctreeCodec final : public RegionCodec {
 public:
  CodecId id() const override { return CodecId::kPclOctree; }

  Status Encode(const PointCloud& cloud, double, std::vector<std::uint8_t>* out,
                Quantisation* used) override {
    out->clear();
    if (used != nullptr) *used = Quantisation{0, 0.001};  // MED_RES: 1 mm point resolution
    auto pcl_cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZRGBA>>();
    pcl_cloud->resize(cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      auto& p = (*pcl_cloud)[i];
      p.x = cloud.positions[i].x(), p.y = cloud.positions[i].y(), p.z = cloud.positions[i].z();
      p.r = cloud.colours_rgb[i][0], p.g = cloud.colours_rgb[i][1], p.b = cloud.colours_rgb[i][2];
      p.a = 255;
    }
    std::stringstream stream;
    if (!cloud.empty()) {
      Compression encoder(pcl::io::MED_RES_ONLINE_COMPRESSION_WITH_COLOR, false);
      encoder.encodePointCloud(pcl_cloud, stream);
    }
    const std::string bytes = stream.str();
    const std::uint32_t n = static_cast<std::uint32_t>(cloud.size());
    const std::uint32_t crc = static_cast<std::uint32_t>(
        crc32(0L, reinterpret_cast<const Bytef*>(bytes.data()), static_cast<uInt>(bytes.size())));
    out->resize(kHeader + bytes.size());
    std::memcpy(out->data(), kMagic, 4);
    std::memcpy(out->data() + 4, &n, 4);
    std::memcpy(out->data() + 8, &crc, 4);
    std::memcpy(out->data() + kHeader, bytes.data(), bytes.size());
    return Status::Ok();
  }

  Status Decode(const std::uint8_t* data, std::size_t size, const DecodeLimits& limits,
                PointCloud* out) override {
    out->clear();
    FR_RETURN_IF_ERROR(CheckOctreeFraming(data, size, limits));
    std::uint32_t n;
    std::memcpy(&n, data + 4, 4);
    if (n == 0) return Status::Ok();
    std::stringstream stream(
        std::string(reinterpret_cast<const char*>(data + kHeader), size - kHeader));
    auto pcl_cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZRGBA>>();
    try {
      Compression decoder(pcl::io::MED_RES_ONLINE_COMPRESSION_WITH_COLOR, false);
      decoder.decodePointCloud(stream, pcl_cloud);
    } catch (const std::bad_alloc&) {
      return ResourceExhaustedError("octree payload: out of memory while decoding");
    } catch (const std::exception& e) {
      return MalformedError(std::string("octree payload: ") + e.what());
    }
    if (pcl_cloud->size() > limits.max_points) {
      return ResourceExhaustedError("octree payload: decoded more points than allowed");
    }
    out->positions.resize(pcl_cloud->size());
    out->colours_rgb.resize(pcl_cloud->size());
    for (std::size_t i = 0; i < pcl_cloud->size(); ++i) {
      const auto& p = (*pcl_cloud)[i];
      out->positions[i] = Eigen::Vector3f(p.x, p.y, p.z);
      out->colours_rgb[i] = {p.r, p.g, p.b};
    }
    if (Status s = CheckFinite(*out, "octree"); !s.ok()) {
      out->clear();
      return s;
    }
    return Status::Ok();
  }
};

}  // namespace

StatusOr<std::unique_ptr<RegionCodec>> MakePclOctreeCodec(const CodecOptions&) {
  return std::unique_ptr<RegionCodec>(std::make_unique<PclOctreeCodec>());
}

#else

StatusOr<std::unique_ptr<RegionCodec>> MakePclOctreeCodec(const CodecOptions&) {
  return UnavailableError("octree codec: this build has no PCL");
}

#endif

}  // namespace fr::codec::internal
