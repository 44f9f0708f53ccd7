// FrameEncoder: one client's per-frame server work — foveate the scene for the client's gaze
// and condition, then encode every region, regions in parallel — producing the RegionChunks of
// one frame. One encoder per client pipeline (not thread-safe itself).
#pragma once

#include <cstdint>
#include <deque>
#include <memory>
#include <vector>

#include "codec/region_codec.h"
#include "core/parallel_executor.h"
#include "foveation/foveated_sampler.h"
#include "proto/messages.h"
#include "remote_server/streaming/scene_producer.h"

namespace fr {

struct FrameEncoderOptions {
  foveation::FoveationOptions foveation;
  codec::CodecId codec = codec::CodecId::kDraco;
  codec::CodecOptions codec_options;
  Status Validate() const;
};

// What one frame is encoded for: the client's gaze (with the Gaze message it came from, echoed
// in every chunk), condition, object filter and message limit, and for adaptive conditions the
// planner that picks the quality factor.
struct EncodeRequest {
  foveation::Gaze gaze;
  foveation::Condition condition;
  proto::ObjectFilter filter;
  std::uint32_t max_message_bytes = proto::kMaxPayloadBytes;
  std::uint32_t gaze_sequence = 0;
  std::int64_t gaze_client_time_us = 0;
  foveation::QualityPlanner* planner = nullptr;
  float rate_estimate_bytes_per_s = 0.0f;  // echoed in the chunks (the client's statistics)
};

// Per region of a plain (non-object) frame: what the rate controller's byte model learns from.
struct RegionEncodeStat {
  int region = 0;
  std::size_t points_in = 0, points_out = 0;
  double voxel_size_m = 0.0, keep_fraction = 1.0;
  std::size_t payload_bytes = 0;
};

struct EncodedFrame {
  std::uint64_t frame_id = 0;
  std::int64_t capture_time_us = 0;
  std::vector<proto::RegionChunk> chunks;  // send_time_us is stamped when sent
  std::size_t points = 0;
  std::size_t payload_bytes = 0;
  std::size_t wire_bytes() const;  // headers + fields + payloads, as sent
  double quality = 1.0;
  foveation::QualityStage stage = foveation::QualityStage::kBase;
  std::vector<RegionEncodeStat> regions;  // plain conditions only
  std::int64_t ready_us = 0;              // steady clock, when encoding finished
  bool map_delta = false;                 // a delta map frame (never dropped for a newer one)
};

// A chunk's payload may hold at most this many bytes per point: the split size for clients
// with a small message limit (raw with normals and radii is 31 B; Draco is far below).
inline constexpr std::size_t kMaxPayloadBytesPerPoint = 40;

class FrameEncoder {
 public:
  // `executor` (not owned) must outlive the encoder; null = single-threaded. A codec that cannot
  // be created (e.g. octree without PCL) makes every Encode() return that error.
  FrameEncoder(const FrameEncoderOptions& options, ParallelExecutor* executor);

  // Object-level conditions (condition.objects != kNone) need `scene.objects`; `filter` selects
  // objects (ignored by the other conditions). Their chunks are one per (object, region), each
  // labelled with its object; with _FOV each object is foveated on its own (Algorithm 2).
  // REF and FOV without a filter stream the whole cloud like FREF and F3 (the references).
  Status Encode(const SceneFrame& scene, const EncodeRequest& request, EncodedFrame* out);
  // Shorthand without rate control or message limit (benchmarks, tests).
  Status Encode(const SceneFrame& scene, const foveation::Gaze& gaze,
                const foveation::Condition& condition, EncodedFrame* out,
                const proto::ObjectFilter& filter = {});

  const foveation::FoveatedFrame& last_foveated() const { return foveated_; }

 private:
  // One chunk to encode: a cloud (a region, an object's region, or a slice of one).
  struct ChunkJob {
    const PointCloud* cloud = nullptr;
    double voxel_m = 0.0;  // quantisation voxel for the codec
    float voxel_size_m = 0.0f, ecc_lo = 0.0f, ecc_hi = 0.0f;
    proto::ObjectLabel object;

    // A foveated region: quantised against its voxel; the untouched fovea (voxel 0) against
    // `v0_m`, its acuity size (foveated quantisation).
    static ChunkJob ForRegion(const foveation::RegionCloud& region, double v0_m,
                              const proto::ObjectLabel& label = {});
    // A cloud sent whole (eccentricity 0..180°), quantised against `voxel_m` (0 = the codec's
    // default).
    static ChunkJob Whole(const PointCloud* cloud, double voxel_m,
                          const proto::ObjectLabel& label = {});
  };
  Status EncodeObjects(const SceneFrame& scene, const EncodeRequest& request, float* partition_ms,
                       float* sampling_ms);
  // Splits jobs_ whose clouds would not fit the client's message limit into slices.
  void SplitLargeJobs(std::uint32_t max_message_bytes);
  // Encodes jobs_ in parallel (largest first) into out->chunks and fills the chunk fields.
  Status EncodeJobs(const SceneFrame& scene, const EncodeRequest& request, float partition_ms,
                    float sampling_ms, EncodedFrame* out);
  std::vector<ChunkJob> jobs_;
  std::deque<PointCloud> slices_;  // clouds of split jobs (stable addresses)
  std::vector<PointCloud> object_clouds_;
  std::vector<foveation::FoveatedFrame> object_foveated_;
  FrameEncoderOptions options_;
  ParallelExecutor* executor_;
  foveation::FoveatedSampler sampler_;
  std::vector<std::unique_ptr<codec::RegionCodec>> codecs_;  // one per worker
  foveation::FoveatedFrame foveated_;
  Status init_status_;
};

}  // namespace fr
