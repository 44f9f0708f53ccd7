// DecoderPool: decodes the regions of one assembled frame in parallel (largest first), each
// worker with its own codec instances. Every payload must hold the point count its chunk
// declared (checked before decoding, so that a payload cannot make a decoder allocate for more);
// octree payloads (PCL's decoder trusts its input) only when `trust_octree` is set.
#pragma once

#include <array>
#include <memory>
#include <vector>

#include "codec/region_codec.h"
#include "core/parallel_executor.h"
#include "user_client/frame_assembler.h"

namespace fr {

struct DecodedRegion {
  int index = 0;
  float voxel_size_m = 0.0f;
  CaptureSpacing capture_spacing;  // how far apart the points were captured (none: invalid)
  float eccentricity_lo_deg = 0.0f, eccentricity_hi_deg = 0.0f;
  std::uint32_t declared_points = 0;
  std::size_t payload_bytes = 0;
  proto::ObjectLabel object;  // the object this chunk belongs to (object-level conditions)
  // Delta map frames: what the chunk does to the client's block map (proto::ChunkKind).
  proto::ChunkKind kind = proto::ChunkKind::kRegion;
  std::array<std::int32_t, 3> block_key{};
  std::uint8_t block_level = 0;
  std::uint32_t block_version = 0, map_sequence = 0;
  PointCloud cloud;
  Status status;  // not OK: the region is left empty
};

struct DecodedFrame {
  std::uint64_t frame_id = 0;
  std::uint16_t region_count = 0;
  bool complete = false;
  // The frame's own fields (times, timings, gaze echo, rate) arrived: with every region chunk,
  // with a delta frame's first chunk only (protocol 6), so a partial delta frame may lack them.
  bool timed = false;
  std::int64_t capture_time_us = 0, send_time_us = 0;  // server clock
  std::int64_t first_rx_us = 0, last_rx_us = 0;        // client clock
  proto::ServerTimings server;
  // The gaze the frame was foveated with (client clock; sequence 0 = none) and rate control.
  std::uint32_t gaze_sequence = 0;
  std::int64_t gaze_client_time_us = 0;
  float quality_scale = 1.0f;
  std::uint8_t quality_stage = 0;
  float rate_estimate_bytes_per_s = 0.0f;
  std::vector<DecodedRegion> regions;  // those that arrived, in region order
  double decode_ms = 0.0;
  std::size_t points() const;
  std::size_t payload_bytes() const;
  int failed_regions() const;
};

class DecoderPool {
 public:
  explicit DecoderPool(std::size_t threads, codec::DecodeLimits limits = {},
                       bool trust_octree = false);
  void Decode(const AssembledFrame& frame, DecodedFrame* out);

 private:
  codec::RegionCodec* CodecFor(std::size_t worker, std::uint8_t id);

  ParallelExecutor executor_;
  codec::DecodeLimits limits_;
  bool trust_octree_;
  // [worker][codec id]
  std::vector<std::array<std::unique_ptr<codec::RegionCodec>, 4>> codecs_;
};

}  // namespace fr
