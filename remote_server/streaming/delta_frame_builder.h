// DeltaFrameBuilder: one client's delta map frames (docs/delta_streaming.md). From the scene's
// block snapshot and the client's gaze and condition it sends removals, then the blocks the
// client lacks or holds too coarse, fovea first, within the frame's byte budget, encoding only
// what the shared cache does not hold. One per client pipeline (not thread-safe itself).
#pragma once

#include <memory>
#include <vector>

#include "remote_server/streaming/delta_map.h"
#include "remote_server/streaming/frame_encoder.h"

namespace fr {

struct DeltaFrameStats {
  std::size_t removals = 0, updates = 0, cache_hits = 0, encoded = 0;
  std::size_t deferred = 0;           // updates left for later frames (budget or block count)
  std::size_t deferred_for_time = 0;  // of which: not cached when the encode budget was spent
  std::size_t held_blocks = 0;
};

class DeltaFrameBuilder {
 public:
  // `cache` is shared with the other clients' builders.
  DeltaFrameBuilder(const FrameEncoderOptions& encoder, const DeltaMapOptions& delta,
                    std::shared_ptr<BlockEncodeCache> cache);

  // The next delta frame; `scene.blocks` must be set and the condition SupportsDeltaMap.
  // `encode_budget_ms` > 0 bounds the time spent encoding blocks the shared cache lacks: once
  // it is spent, only cached encodings are sent and the other updates wait for later frames
  // (fovea first; blocks inside the fovea, widened by the gaze's uncertainty, never wait). A
  // saccade onto unseen blocks otherwise makes one frame encode for several frame intervals and the
  // frames behind it are skipped.
  Status Build(const SceneFrame& scene, const EncodeRequest& request, std::size_t budget_bytes,
               EncodedFrame* out, double encode_budget_ms = 0.0);
  // The client emptied its block map: everything is sent again.
  void Resync() { state_.Reset(); }
  const DeltaMapState& state() const { return state_; }
  const DeltaFrameStats& last_stats() const { return stats_; }

 private:
  FrameEncoderOptions encoder_options_;
  DeltaMapOptions options_;
  std::shared_ptr<BlockEncodeCache> cache_;
  foveation::FoveatedSampler sampler_;  // the acuity chain (BandVoxelSizeM) only
  std::unique_ptr<codec::RegionCodec> codec_;
  Status init_status_;
  DeltaMapState state_;
  DeltaFrameStats stats_;
  std::vector<int> required_;
  std::vector<double> eccentricity_;
  std::vector<BlockKey> removals_;
  std::vector<DeltaMapState::Update> updates_;
};

}  // namespace fr
