#include "user_client/decoder_pool.h"

#include <algorithm>
#include <atomic>
#include <numeric>

#include "core/clock.h"

namespace fr {

std::size_t DecodedFrame::points() const {
  std::size_t n = 0;
  for (const auto& r : regions) n += r.cloud.size();
  return n;
}

std::size_t DecodedFrame::payload_bytes() const {
  std::size_t n = 0;
  for (const auto& r : regions) n += r.payload_bytes;
  return n;
}

int DecodedFrame::failed_regions() const {
  int n = 0;
  for (const auto& r : regions) n += !r.status.ok();
  return n;
}

DecoderPool::DecoderPool(std::size_t threads, codec::DecodeLimits limits, bool trust_octree)
    : executor_(threads),
      limits_(limits),
      trust_octree_(trust_octree),
      codecs_(executor_.workers()) {}

codec::RegionCodec* DecoderPool::CodecFor(std::size_t worker, std::uint8_t id) {
  if (!codec::IsKnownCodecId(id)) return nullptr;
  auto& slot = codecs_[worker][id];
  if (!slot) {
    auto c = codec::MakeCodec(static_cast<codec::CodecId>(id));
    if (!c.ok()) return nullptr;
    slot = std::move(c).value();
  }
  return slot.get();
}

void DecoderPool::Decode(const AssembledFrame& frame, DecodedFrame* out) {
  const StageTimer timer;
  out->frame_id = frame.frame_id;
  out->region_count = frame.region_count;
  out->complete = frame.complete;
  out->first_rx_us = frame.first_rx_us;
  out->last_rx_us = frame.last_rx_us;
  const std::size_t n = frame.chunks.size();
  out->regions.resize(n);
  const auto with_fields = std::find_if(frame.chunks.begin(), frame.chunks.end(),
                                        [](const proto::RegionChunk& c) { return c.frame_fields; });
  out->timed = with_fields != frame.chunks.end();
  if (out->timed) {
    const proto::RegionChunk& c = *with_fields;
    out->capture_time_us = c.capture_time_us;
    out->send_time_us = c.send_time_us;
    out->server = c.timings;
    out->gaze_sequence = c.gaze_sequence;
    out->gaze_client_time_us = c.gaze_client_time_us;
    out->quality_scale = c.quality_scale;
    out->quality_stage = c.quality_stage;
    out->rate_estimate_bytes_per_s = c.rate_estimate_bytes_per_s;
  }
  std::vector<std::size_t> sizes(n);
  for (std::size_t i = 0; i < n; ++i) sizes[i] = frame.chunks[i].payload.size();
  executor_.ForEachLargestFirst(sizes, [&](std::size_t worker, std::size_t i) {
    {
      const proto::RegionChunk& c = frame.chunks[i];
      DecodedRegion& r = out->regions[i];
      r.index = c.region_index;
      r.voxel_size_m = c.voxel_size_m;
      r.capture_spacing = proto::CaptureSpacingOf(c);
      r.object = c.object;
      r.eccentricity_lo_deg = c.eccentricity_lo_deg;
      r.eccentricity_hi_deg = c.eccentricity_hi_deg;
      r.declared_points = c.point_count;
      r.payload_bytes = c.payload.size();
      r.kind = c.kind;
      r.block_key = c.block_key;
      r.block_level = c.block_level;
      r.block_version = c.block_version;
      r.map_sequence = c.map_sequence;
      if (c.kind == proto::ChunkKind::kBlockRemove || c.kind == proto::ChunkKind::kMapHeartbeat) {
        r.status = Status::Ok();  // no payload (the parser checked)
        r.cloud.clear();
        return;
      }
      codec::RegionCodec* codec = CodecFor(worker, c.codec);
      if (codec == nullptr) {
        r.status = MalformedError("region " + std::to_string(c.region_index) + ": unknown codec " +
                                  std::to_string(c.codec));
        r.cloud.clear();
        return;
      }
      const bool octree = c.codec == static_cast<std::uint8_t>(codec::CodecId::kPclOctree);
      if (octree && !trust_octree_) {
        r.status = UnavailableError("region " + std::to_string(c.region_index) +
                                    ": octree payloads are decoded only from a trusted server "
                                    "(PCL's decoder does not validate its input)");
        r.cloud.clear();
        return;
      }
      codec::DecodeLimits limits = limits_;
      limits.declared_points = c.point_count;
      r.status = codec->Decode(c.payload.data(), c.payload.size(), limits, &r.cloud);
      // The octree codec quantises to its own voxel grid: its count may differ from the input's.
      if (r.status.ok() && !octree && r.cloud.size() != c.point_count) {
        r.status = MalformedError("region " + std::to_string(c.region_index) + ": decoded " +
                                  std::to_string(r.cloud.size()) + " points, chunk declared " +
                                  std::to_string(c.point_count));
      }
      if (!r.status.ok()) r.cloud.clear();
    }
  });
  out->decode_ms = timer.ElapsedMs();
}

}  // namespace fr
