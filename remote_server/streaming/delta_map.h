// Delta map streaming (docs/delta_streaming.md): instead of re-sending the foveated map every
// frame, each client holds a persistent block map and the server sends only what it lacks.
//
//  * Levels. Every block can be sent on a fixed ladder: level 0 = all of its surfels, level
//    l >= 1 = one point per world-aligned voxel of base·2^(l-1). Clients at different gazes and
//    distances share these encodings.
//  * The required level of a block for a gaze (RequiredBlockLevel) is the finest the condition
//    asks for anywhere in it: the region of its nearest point in angle, that region's voxel
//    (the same acuity chain as the region streams, FoveatedSampler::BandVoxelSizeM), rounded
//    down to the ladder; the fovea takes level 0.
//  * Per client (DeltaMapState): which (level, version) it holds per block. A frame sends the
//    removals, then, fovea first, every block whose version changed or whose required level is
//    finer than the one held, within the frame's byte budget; coarsening costs nothing.
//  * Encode once (BlockEncodeCache): encodings are cached per (block, level, version, codec),
//    shared by every client, bounded in bytes (least recently used evicted).
#pragma once

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <list>
#include <memory>
#include <mutex>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "codec/region_codec.h"
#include "foveation/condition.h"
#include "foveation/foveated_sampler.h"
#include "foveation/gaze.h"
#include "proto/messages.h"
#include "remote_server/streaming/map_blocks.h"

namespace fr {

struct DeltaMapOptions {
  double base_voxel_m = 0.005;  // level 1's voxel
  int max_level = 8;            // level 8: 0.64 m voxels
  // Level 0 keeps every surfel; its positions are quantised as if its voxel were this (the
  // region streams quantise the fovea with its acuity size, about a millimetre at 2 m).
  double level0_quantisation_voxel_m = 0.001;
  // Per frame, when the condition is not `auto` (whose budget is the rate controller's).
  std::size_t max_frame_bytes = std::size_t{1} << 20;
  std::size_t max_blocks_per_frame = 1024;
  // Per frame, encoding what the shared cache lacks may take at most this share of the source's
  // frame interval; the rest waits for later frames (fovea first). A session must finish a frame
  // within one interval to keep up with the source, and the plan, the send and, on a small
  // machine, the capture and a client share that interval; 0: unbounded.
  double encode_share_of_frame = 1.0 / 3.0;
  std::size_t cache_bytes = std::size_t{256} << 20;
  // A held block finer than its required level by more than this many levels is sent again at
  // the required level, so that what a client renders stays near what its gaze needs (each
  // level is 4× the points of the next on a surface); -1: never (the client keeps the finest
  // level it received). The margin is hysteresis: a block on a band edge does not flip.
  int coarsen_margin_levels = -1;
  Status Validate() const;
};

// The voxel of `level` (0 for level 0: untouched).
double BlockLevelVoxelM(int level, const DeltaMapOptions& options);

// How a block lies for a gaze: the smallest eccentricity any of its bounding box's points can
// have (0 when the gaze ray passes through the box) and the eye's distance to its centroid.
struct BlockView {
  double min_eccentricity_deg = 0.0;
  double distance_m = 0.0;
};
BlockView ViewOfBlock(const MapBlock& block, const foveation::Gaze& gaze);

// Whether a condition can be streamed as a delta map (banded, uniform F0 and FREF; not
// continuous, objects or `auto`'s ladder, which stay on the region streams).
bool SupportsDeltaMap(const foveation::Condition& condition);

// d0 of the thesis' chain from the blocks: the eye's distance to the centroid of the map points
// inside the 5° fovea cone, else to the point nearest the gaze ray in angle, else `fallback_m`.
double FoveaDistanceFromBlocks(const BlockSnapshot& snapshot, const foveation::Gaze& gaze,
                               double fovea_deg, double fallback_m);

// The ladder level block `view` needs under `condition` (SupportsDeltaMap) for fovea distance
// `d0_m`; the gaze uncertainty widens the fovea and parafovea as in the region streams.
int RequiredBlockLevel(const foveation::Condition& condition,
                       const foveation::FoveatedSampler& sampler, const BlockView& view,
                       double d0_m, double uncertainty_deg, const DeltaMapOptions& options);

struct HeldBlock {
  std::uint8_t level = 0;
  std::uint32_t version = 0;
};

// What one client holds. Not thread-safe (one per client pipeline).
class DeltaMapState {
 public:
  struct Update {
    const MapBlock* block = nullptr;
    int level = 0;
    double eccentricity_deg = 0.0;  // priority: smallest first
  };
  // Held blocks the snapshot no longer has, and the blocks to send with their levels, fovea
  // first. `required[i]` is the level snapshot.blocks[i] needs; with `coarsen_margin` >= 0 a
  // block held finer than that by more than the margin is sent again too (at its level).
  void Plan(const BlockSnapshot& snapshot, const std::vector<int>& required,
            const std::vector<double>& eccentricity_deg, std::vector<BlockKey>* removals,
            std::vector<Update>* updates, int coarsen_margin = -1) const;
  void CommitUpdate(const BlockKey& key, int level, std::uint32_t version);
  void CommitRemoval(const BlockKey& key);
  // The client emptied its map (a resync): everything is sent again, and the sequence restarts
  // at 1 (which tells the client that this frame starts its map afresh).
  void Reset() {
    held_.clear();
    sequence_ = 0;
  }
  const HeldBlock* Held(const BlockKey& key) const;
  std::size_t held_blocks() const { return held_.size(); }
  // The next delta frame's sequence number (1, 2, 3, ...).
  std::uint32_t NextSequence() { return ++sequence_; }

 private:
  std::unordered_map<BlockKey, HeldBlock, BlockKeyHash> held_;
  std::uint32_t sequence_ = 0;
};

struct EncodedBlock {
  std::vector<std::uint8_t> payload;
  std::uint32_t points = 0;
  float voxel_size_m = 0.0f;  // the level's voxel (0: level 0)
};

struct BlockCacheStats {
  std::uint64_t hits = 0, misses = 0, evictions = 0;
  std::size_t bytes = 0, entries = 0;
};

// Thread-safe; shared by every session of a server.
class BlockEncodeCache {
 public:
  explicit BlockEncodeCache(std::size_t max_bytes) : max_bytes_(max_bytes) {}
  struct Key {
    BlockKey block{};
    std::uint8_t level = 0, codec = 0;
    std::uint32_t version = 0;
    bool operator==(const Key& o) const {
      return block == o.block && level == o.level && codec == o.codec && version == o.version;
    }
  };
  std::shared_ptr<const EncodedBlock> Find(const Key& key);
  // Stores `value` unless another thread stored this key first; returns what is stored.
  std::shared_ptr<const EncodedBlock> Insert(const Key& key,
                                             std::shared_ptr<const EncodedBlock> value);
  // The cached encoding of `key`, or, on a miss, `encode`'s, stored. Encodes once: a caller that
  // misses a key another thread is encoding waits for that encoding instead of repeating it
  // (with many clients the same changed block is missed by all of them in the same frame).
  // `*encoded_here` tells whether this call encoded.
  StatusOr<std::shared_ptr<const EncodedBlock>> FindOrEncode(
      const Key& key, const std::function<Status(EncodedBlock*)>& encode, bool* encoded_here);
  BlockCacheStats stats() const;

 private:
  struct KeyHash {
    std::size_t operator()(const Key& k) const {
      return BlockKeyHash{}(k.block) ^ (std::size_t{k.level} << 40) ^ (std::size_t{k.codec} << 48) ^
             (std::size_t{k.version} * 0x9E3779B97F4A7C15ull);
    }
  };
  using Lru = std::list<std::pair<Key, std::shared_ptr<const EncodedBlock>>>;
  std::size_t max_bytes_;
  mutable std::mutex mutex_;
  Lru lru_;  // most recent first
  std::unordered_map<Key, Lru::iterator, KeyHash> index_;
  std::unordered_set<Key, KeyHash> in_flight_;  // being encoded by some caller
  std::condition_variable encoded_cv_;
  BlockCacheStats stats_;
};

// Samples `block` at `level` and encodes it with `codec` (the cache's miss path).
Status EncodeBlock(const MapBlock& block, int level, const DeltaMapOptions& options,
                   codec::RegionCodec* codec, EncodedBlock* out);

}  // namespace fr
