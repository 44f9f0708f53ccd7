// Region codecs: one foveated region's points <-> bytes.
//
//   kDraco      Draco 1.5 kd-tree point-cloud coding: positions quantised to a per-region bit
//               count over the region's bounding box, colours uint8 lossless, normals optional.
//   kRaw        uncompressed float32 xyz + uint8 rgb (+ normals, radii): the FREF-raw reference.
//   kPclOctree  PCL's OctreePointCloudCompression (MED_RES_ONLINE with colour), for comparison.
//
// Foveated compression (thesis future work): the quantisation step of each region follows its
// voxel size — position bits are chosen so that step = range / (2^bits − 1) is at most
// `step_fraction` of the region's voxel (the fovea uses its acuity size v0), so the fovea gets
// the finest quantisation and the periphery the coarsest.
//
// Decoders treat their input as untrusted: sizes, counts and structure are checked before
// anything is allocated for them, decoded positions must be finite, a truncated or corrupt
// payload is an error (kMalformed), an allocation failure kResourceExhausted, never a crash.
// (The PCL octree codec validates only its own framing: decode it from trusted peers only.)
// Codecs hold no state between calls and are safe to use from one thread each (create one per
// decoder thread).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/point_cloud.h"
#include "core/status.h"

namespace fr::codec {

enum class CodecId : std::uint8_t { kRaw = 1, kDraco = 2, kPclOctree = 3 };
const char* CodecIdToString(CodecId id);
StatusOr<CodecId> CodecIdFromString(const std::string& s);  // "raw" | "draco" | "octree"
bool IsKnownCodecId(std::uint8_t id);

struct CodecOptions {
  // Position bits when foveated quantisation is off (and for regions with no voxel size).
  int position_bits = 11;
  // Foveated compression: bits from the region's voxel size (see file comment).
  bool foveated_quantisation = true;
  // Quantisation step as a fraction of the region's voxel size. Default 0.5.
  double step_fraction = 0.5;
  int min_position_bits = 6;   // range 1..30
  int max_position_bits = 20;  // range min..30
  // Draco encoder/decoder speed 0 (best compression) .. 10 (fastest). Default 10: on a whole
  // 300 k-point ICL-NUIM frame (11 bits, one thread) it encodes in 85 ms median against 98 ms at
  // Draco's default 7, and into 712 kB against 873 kB (foveation_bench BM_DracoEncodeFref/10
  // and /7; docs/benchmarks.md).
  int draco_speed = 10;
  bool encode_normals = false;
  Status Validate() const;
};

// What a decoder may produce from one untrusted payload. `declared_points` is the count the
// chunk announced (0 = unknown): a payload that claims another count is refused before it is
// decoded, so a few bytes can never make a decoder allocate for more than
// min(declared_points, max_points) points.
struct DecodeLimits {
  std::uint32_t max_points = 2'000'000;  // per chunk (the server splits larger regions)
  std::uint32_t declared_points = 0;
  // The densest payload a real cloud makes: a compressed payload claiming more points than this
  // per byte is a decompression bomb (identical points code to almost nothing: 82 bytes of Draco
  // hold two million), refused before it is decoded. Real chunks hold under 1 point a byte
  // (docs/security.md).
  std::uint32_t max_points_per_byte = 64;
};

// Per-region quantisation chosen by ChoosePositionBits.
struct Quantisation {
  int position_bits = 11;
  double step_m = 0.0;  // range / (2^bits - 1); 0 for lossless codecs
};

// Bits so that (extent / (2^bits - 1)) <= step_fraction * voxel_m, clamped to the options'
// range; `voxel_m` <= 0 uses options.position_bits.
Quantisation ChoosePositionBits(double extent_m, double voxel_m, const CodecOptions& options);

class RegionCodec {
 public:
  virtual ~RegionCodec() = default;
  virtual CodecId id() const = 0;
  // Appends nothing: `out` is overwritten. `voxel_m` is the region's voxel size (0 = none).
  virtual Status Encode(const PointCloud& cloud, double voxel_m, std::vector<std::uint8_t>* out,
                        Quantisation* used = nullptr) = 0;
  // Decodes `size` bytes into `out` (overwritten).
  virtual Status Decode(const std::uint8_t* data, std::size_t size, const DecodeLimits& limits,
                        PointCloud* out) = 0;
};

// Checks that every decoded position (and normal, radius) is finite.
Status CheckFinite(const PointCloud& cloud, const char* codec_name);

// Creates a codec; kPclOctree is unavailable when the build has no PCL (kUnavailable).
StatusOr<std::unique_ptr<RegionCodec>> MakeCodec(CodecId id, const CodecOptions& options = {});

}  // namespace fr::codec
