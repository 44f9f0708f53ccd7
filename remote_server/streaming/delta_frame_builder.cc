#include "remote_server/streaming/delta_frame_builder.h"

#include <algorithm>
#include <string>

#include "core/clock.h"
#include "core/visual_field.h"

namespace fr {
namespace {

// True when `block`'s capture spacing (if any) at the corner of its bounds farthest along the
// capture's axis is larger than `voxel_m` (0: the block's own samples, always).
bool SpacingMayExceedVoxel(const MapBlock& block, float voxel_m) {
  const CaptureSpacing& s = block.capture_spacing;
  if (!s.valid()) return false;
  if (voxel_m <= 0.0f) return true;
  float widest = 0.0f;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3f corner(i & 1 ? block.hi.x() : block.lo.x(),
                                 i & 2 ? block.hi.y() : block.lo.y(),
                                 i & 4 ? block.hi.z() : block.lo.z());
    widest = std::max(widest, s.SpacingM(corner));
  }
  return widest > voxel_m;
}

}  // namespace

DeltaFrameBuilder::DeltaFrameBuilder(const FrameEncoderOptions& encoder,
                                     const DeltaMapOptions& delta,
                                     std::shared_ptr<BlockEncodeCache> cache)
    : encoder_options_(encoder),
      options_(delta),
      cache_(std::move(cache)),
      sampler_(encoder.foveation) {
  auto c = codec::MakeCodec(encoder.codec, encoder.codec_options);
  if (c.ok()) {
    codec_ = std::move(c).value();
  } else {
    init_status_ = c.status();
  }
}

Status DeltaFrameBuilder::Build(const SceneFrame& scene, const EncodeRequest& request,
                                std::size_t budget_bytes, EncodedFrame* out,
                                double encode_budget_ms) {
  FR_RETURN_IF_ERROR(init_status_);
  if (scene.blocks == nullptr) return InternalError("delta map frame without a block snapshot");
  if (!SupportsDeltaMap(request.condition)) {
    return InvalidArgumentError("condition " + request.condition.name +
                                " cannot be streamed as a delta map");
  }
  const BlockSnapshot& snapshot = *scene.blocks;
  const foveation::Condition& condition = request.condition;
  const StageTimer plan_timer;
  const double fovea_deg =
      condition.bounds_deg.empty() ? kFoveaBoundDeg : condition.bounds_deg.front();
  const double d0 = FoveaDistanceFromBlocks(snapshot, request.gaze, fovea_deg,
                                            encoder_options_.foveation.fallback_distance_m);
  const std::size_t n = snapshot.blocks.size();
  required_.resize(n);
  eccentricity_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const BlockView view = ViewOfBlock(snapshot.blocks[i], request.gaze);
    eccentricity_[i] = view.min_eccentricity_deg;
    required_[i] =
        RequiredBlockLevel(condition, sampler_, view, d0, request.gaze.uncertainty_deg, options_);
  }
  state_.Plan(snapshot, required_, eccentricity_, &removals_, &updates_,
              options_.coarsen_margin_levels);
  const float plan_ms = static_cast<float>(plan_timer.ElapsedMs());

  stats_ = {};
  out->frame_id = scene.frame_id;
  out->capture_time_us = scene.capture_time_us;
  out->chunks.clear();
  out->regions.clear();
  out->points = out->payload_bytes = 0;
  out->quality = 1.0;
  out->stage = foveation::QualityStage::kBase;
  out->map_delta = true;
  const std::size_t max_chunks = options_.max_blocks_per_frame;
  for (const BlockKey& key : removals_) {
    if (out->chunks.size() >= max_chunks) break;
    proto::RegionChunk c;
    c.kind = proto::ChunkKind::kBlockRemove;
    c.block_key = key;
    out->chunks.push_back(std::move(c));
    state_.CommitRemoval(key);
    ++stats_.removals;
  }
  const StageTimer encode_timer;
  const auto codec_id = static_cast<std::uint8_t>(encoder_options_.codec);
  std::size_t budget_used = 0;
  for (const DeltaMapState::Update& u : updates_) {
    if (out->chunks.size() >= max_chunks) {
      ++stats_.deferred;
      continue;
    }
    // The finest level at or above the required one whose encoding fits the client's message
    // limit (a dense block at level 0 may not fit a small limit).
    std::shared_ptr<const EncodedBlock> encoded;
    int level = u.level;
    const auto fits = [&](const std::shared_ptr<const EncodedBlock>& e) {
      return e != nullptr && e->payload.size() + 256 <= request.max_message_bytes;
    };
    // The fovea never waits for time (only for bytes): it is what the user looks at.
    const bool foveal = u.eccentricity_deg < fovea_deg + request.gaze.uncertainty_deg;
    if (stats_.updates > 0 && !foveal && encode_budget_ms > 0.0 &&
        encode_timer.ElapsedMs() >= encode_budget_ms) {
      // The encode budget is spent: a cached encoding still goes out, a miss waits.
      encoded = cache_->Find(
          {u.block->key, static_cast<std::uint8_t>(level), codec_id, u.block->version});
      if (!fits(encoded)) {
        ++stats_.deferred;
        ++stats_.deferred_for_time;
        continue;
      }
      ++stats_.cache_hits;
    }
    for (; !fits(encoded) && level <= options_.max_level; ++level) {
      const BlockEncodeCache::Key key{u.block->key, static_cast<std::uint8_t>(level), codec_id,
                                      u.block->version};
      bool encoded_here = false;
      auto found = cache_->FindOrEncode(
          key,
          [&](EncodedBlock* fresh) {
            return EncodeBlock(*u.block, level, options_, codec_.get(), fresh);
          },
          &encoded_here);
      FR_RETURN_IF_ERROR(found.status());
      encoded = std::move(found).value();
      ++(encoded_here ? stats_.encoded : stats_.cache_hits);
      if (fits(encoded)) break;
    }
    if (level > options_.max_level) {
      return ResourceExhaustedError(
          "block (" + std::to_string(u.block->key[0]) + ", " + std::to_string(u.block->key[1]) +
          ", " + std::to_string(u.block->key[2]) + ") does not fit the client's " +
          std::to_string(request.max_message_bytes) + "-byte message limit at any level");
    }
    // Within the budget, but never an empty frame when something is due.
    if (stats_.updates > 0 && budget_used + encoded->payload.size() > budget_bytes) {
      ++stats_.deferred;
      continue;
    }
    budget_used += encoded->payload.size();
    proto::RegionChunk c;
    c.kind = proto::ChunkKind::kBlockUpdate;
    c.block_key = u.block->key;
    c.block_level = static_cast<std::uint8_t>(level);
    c.block_version = u.block->version;
    c.voxel_size_m = encoded->voxel_size_m;
    c.eccentricity_lo_deg = c.eccentricity_hi_deg = static_cast<float>(u.eccentricity_deg);
    c.codec = codec_id;
    c.point_count = encoded->points;
    // The capture's spacing only where it may exceed the level's voxel somewhere in the block
    // (the client sizes a sample by the larger of the two): 25 bytes a chunk otherwise spent.
    if (SpacingMayExceedVoxel(*u.block, encoded->voxel_size_m)) {
      SetCaptureSpacing(u.block->capture_spacing, &c);
    }
    c.payload = encoded->payload;
    out->points += encoded->points;
    out->payload_bytes += c.payload.size();
    out->chunks.push_back(std::move(c));
    state_.CommitUpdate(u.block->key, level, u.block->version);
    ++stats_.updates;
  }
  if (out->chunks.empty()) {
    proto::RegionChunk c;
    c.kind = proto::ChunkKind::kMapHeartbeat;
    out->chunks.push_back(std::move(c));
  }
  const float encoding_ms = static_cast<float>(encode_timer.ElapsedMs());
  const std::uint32_t sequence = state_.NextSequence();
  const std::size_t count = out->chunks.size();
  for (std::size_t i = 0; i < count; ++i) {
    proto::RegionChunk& c = out->chunks[i];
    c.frame_id = scene.frame_id;
    c.region_index = static_cast<std::uint16_t>(i);
    c.region_count = static_cast<std::uint16_t>(count);
    c.capture_time_us = scene.capture_time_us;
    c.timings.log_read_ms = scene.log_read_ms;
    c.timings.conversion_ms = scene.conversion_ms;
    c.timings.partition_ms = plan_ms;
    c.timings.sampling_ms = 0.0f;  // part of encoding: a cache miss samples and encodes
    c.timings.encoding_ms = encoding_ms;
    c.gaze_sequence = request.gaze_sequence;
    c.gaze_client_time_us = request.gaze_client_time_us;
    c.rate_estimate_bytes_per_s = request.rate_estimate_bytes_per_s;
    c.map_sequence = sequence;
    c.frame_fields = i == 0;  // the others leave the frame's fields to the first (protocol 6)
  }
  stats_.held_blocks = state_.held_blocks();
  out->ready_us = SteadyNowMicros();
  return Status::Ok();
}

}  // namespace fr
