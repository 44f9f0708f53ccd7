#include "user_client/block_map.h"

#include <algorithm>

namespace fr {

void ClientBlockMap::Clear() {
  blocks_.clear();
  points_ = 0;
  last_sequence_ = 0;
}

ClientBlockMap::Result ClientBlockMap::Apply(DecodedFrame* frame) {
  const bool is_map = std::any_of(frame->regions.begin(), frame->regions.end(), [](const auto& r) {
    return r.kind != proto::ChunkKind::kRegion;
  });
  if (!is_map) {
    Clear();
    waiting_for_resync_ = false;
    return Result::kNotAMapFrame;
  }
  const std::uint32_t sequence = frame->regions.front().map_sequence;
  // Sequence 1 starts a map afresh: the server's first delta frame for this client, or its
  // answer to a resync. Any other frame must follow the last one applied, complete.
  Result result = Result::kApplied;
  if (sequence == 1) {
    Clear();
    waiting_for_resync_ = false;
  }
  const bool lost = !frame->complete ||
                    (sequence != 1 && (last_sequence_ == 0 || sequence != last_sequence_ + 1));
  if (lost && !waiting_for_resync_) {
    // Ask once. Until the answer (sequence 1) the frames are still applied: each update is a
    // whole block, so what is shown is right, only incomplete.
    Clear();
    waiting_for_resync_ = true;
    ++resyncs_;
    result = Result::kNeedsResync;
  }
  for (DecodedRegion& r : frame->regions) {
    switch (r.kind) {
      case proto::ChunkKind::kBlockUpdate: {
        Block& b = blocks_[r.block_key];
        points_ -= b.cloud.size();
        b.level = r.block_level;
        b.version = r.block_version;
        b.voxel_size_m = r.voxel_size_m;
        b.capture_spacing = r.capture_spacing;
        b.cloud = std::move(r.cloud);
        points_ += b.cloud.size();
        break;
      }
      case proto::ChunkKind::kBlockRemove: {
        auto it = blocks_.find(r.block_key);
        if (it != blocks_.end()) {
          points_ -= it->second.cloud.size();
          blocks_.erase(it);
        }
        break;
      }
      default:
        break;
    }
  }
  last_sequence_ = sequence;
  if (points_ > max_points_) {
    Clear();
    return Result::kTooLarge;
  }
  return result;
}

std::vector<gl::RenderRegion> ClientBlockMap::RenderRegions() const {
  std::vector<gl::RenderRegion> out;
  out.reserve(blocks_.size());
  for (const auto& [key, b] : blocks_) out.push_back({&b.cloud, b.voxel_size_m, b.capture_spacing});
  return out;
}

}  // namespace fr
