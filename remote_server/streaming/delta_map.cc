#include "remote_server/streaming/delta_map.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/units.h"
#include "foveation/gaze_cone_partitioner.h"
#include "foveation/voxel_grid.h"

namespace fr {
namespace {

// The cosine of a point's eccentricity (-1 at the eye itself, which no gaze sees): comparing
// cosines spares an acos per point, which was 5 % of the server's CPU with 8 clients (perf).
double CosEccentricity(const foveation::Gaze& gaze, const Eigen::Vector3d& direction,
                       const Eigen::Vector3f& p) {
  const Eigen::Vector3d v = (p - gaze.origin_m).cast<double>();
  const double n = v.norm();
  return n == 0.0 ? -1.0 : v.dot(direction) / n;
}

}  // namespace

Status DeltaMapOptions::Validate() const {
  if (!(base_voxel_m >= 1e-4 && base_voxel_m <= 1.0))
    return InvalidArgumentError("delta map: base voxel must be in [0.1 mm, 1 m]");
  if (max_level < 1 || max_level > proto::kMaxBlockLevel)
    return InvalidArgumentError("delta map: max level must be in [1, " +
                                std::to_string(proto::kMaxBlockLevel) + "]");
  if (!(level0_quantisation_voxel_m > 0.0))
    return InvalidArgumentError("delta map: level-0 quantisation voxel must be > 0");
  if (coarsen_margin_levels < -1)
    return InvalidArgumentError("delta map: coarsen margin must be >= 0 levels, or -1 (never)");
  if (!(encode_share_of_frame >= 0.0 && encode_share_of_frame <= 1.0))
    return InvalidArgumentError("delta map: encode share of the frame interval must be in [0, 1]");
  if (max_frame_bytes < 1024) return InvalidArgumentError("delta map: frame budget under 1 KiB");
  if (max_blocks_per_frame < 1 || max_blocks_per_frame + 1 > proto::kMaxRegions)
    return InvalidArgumentError("delta map: blocks per frame must be in [1, " +
                                std::to_string(proto::kMaxRegions - 1) + "]");
  return Status::Ok();
}

double BlockLevelVoxelM(int level, const DeltaMapOptions& o) {
  return level <= 0 ? 0.0 : o.base_voxel_m * std::ldexp(1.0, level - 1);
}

BlockView ViewOfBlock(const MapBlock& block, const foveation::Gaze& gaze) {
  // The box's bounding sphere: its nearest point in angle is at most its angular radius closer
  // to the gaze ray than its centre (conservative: never coarser than the block's points need).
  const Eigen::Vector3f centre = 0.5f * (block.lo + block.hi);
  const double radius = 0.5 * (block.hi - block.lo).norm();
  const Eigen::Vector3f to_centre = centre - gaze.origin_m;
  const double dist = to_centre.norm();
  BlockView v;
  v.distance_m = (block.centroid - gaze.origin_m).norm();
  if (dist <= radius || dist <= 0.0) return v;  // the eye is inside the sphere
  const double cosine = std::clamp<double>(to_centre.dot(gaze.direction) / dist, -1.0, 1.0);
  const double centre_deg = RadToDeg(std::acos(cosine));
  const double radius_deg = RadToDeg(std::asin(std::min(1.0, radius / dist)));
  v.min_eccentricity_deg = std::max(0.0, centre_deg - radius_deg);
  return v;
}

bool SupportsDeltaMap(const foveation::Condition& c) {
  using foveation::ConditionKind;
  if (c.objects != foveation::ObjectSelection::kNone || c.adaptive) return false;
  return c.kind == ConditionKind::kBanded || c.kind == ConditionKind::kUniform ||
         c.kind == ConditionKind::kReference;
}

double FoveaDistanceFromBlocks(const BlockSnapshot& snapshot, const foveation::Gaze& gaze,
                               double fovea_deg, double fallback_m) {
  const Eigen::Vector3d direction = gaze.direction.cast<double>();
  const double cos_fovea = std::cos(DegToRad(fovea_deg));
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  std::size_t n = 0;
  const MapBlock* nearest = nullptr;
  double nearest_deg = 1e9;
  for (const MapBlock& b : snapshot.blocks) {
    const double e = ViewOfBlock(b, gaze).min_eccentricity_deg;
    if (e < nearest_deg) nearest_deg = e, nearest = &b;
    if (e > fovea_deg) continue;
    for (const auto& p : b.points->positions) {
      if (CosEccentricity(gaze, direction, p) >= cos_fovea) sum += p.cast<double>(), ++n;
    }
  }
  if (n > 0) return (sum / static_cast<double>(n) - gaze.origin_m.cast<double>()).norm();
  if (nearest == nullptr) return fallback_m;
  double best_cos = -2.0, best = fallback_m;
  for (const auto& p : nearest->points->positions) {
    const double c = CosEccentricity(gaze, direction, p);
    if (c > best_cos) best_cos = c, best = (p - gaze.origin_m).norm();
  }
  return best;
}

int RequiredBlockLevel(const foveation::Condition& c, const foveation::FoveatedSampler& sampler,
                       const BlockView& view, double d0_m, double uncertainty_deg,
                       const DeltaMapOptions& o) {
  using foveation::ConditionKind;
  if (c.kind == ConditionKind::kReference) return 0;
  int region = 0;
  if (c.kind == ConditionKind::kBanded) {
    const std::vector<double> bounds = foveation::WidenedBoundsDeg(c.bounds_deg, uncertainty_deg);
    region = static_cast<int>(bounds.size());
    for (std::size_t i = 0; i < bounds.size(); ++i) {
      if (view.min_eccentricity_deg <= bounds[i]) {
        region = static_cast<int>(i);
        break;
      }
    }
    if (region == 0) return 0;  // the fovea is never thinned
  }
  const double voxel = sampler.BandVoxelSizeM(c, region, d0_m);
  if (!(voxel >= o.base_voxel_m)) return 0;
  const int level = 1 + static_cast<int>(std::floor(std::log2(voxel / o.base_voxel_m) + 1e-9));
  return std::min(level, o.max_level);
}

void DeltaMapState::Plan(const BlockSnapshot& snapshot, const std::vector<int>& required,
                         const std::vector<double>& eccentricity_deg,
                         std::vector<BlockKey>* removals, std::vector<Update>* updates,
                         int coarsen_margin) const {
  removals->clear();
  updates->clear();
  for (const auto& [key, held] : held_) {
    if (snapshot.Find(key) == nullptr) removals->push_back(key);
  }
  std::sort(removals->begin(), removals->end());
  for (std::size_t i = 0; i < snapshot.blocks.size(); ++i) {
    const MapBlock& b = snapshot.blocks[i];
    const HeldBlock* h = Held(b.key);
    const bool too_fine = coarsen_margin >= 0 && h != nullptr &&
                          required[i] - static_cast<int>(h->level) > coarsen_margin;
    if (h == nullptr || h->version != b.version || h->level > required[i] || too_fine) {
      updates->push_back({&b, required[i], eccentricity_deg[i]});
    }
  }
  std::stable_sort(updates->begin(), updates->end(), [](const Update& a, const Update& b) {
    return a.eccentricity_deg < b.eccentricity_deg;
  });
}

void DeltaMapState::CommitUpdate(const BlockKey& key, int level, std::uint32_t version) {
  held_[key] = {static_cast<std::uint8_t>(level), version};
}

void DeltaMapState::CommitRemoval(const BlockKey& key) { held_.erase(key); }

const HeldBlock* DeltaMapState::Held(const BlockKey& key) const {
  auto it = held_.find(key);
  return it == held_.end() ? nullptr : &it->second;
}

std::shared_ptr<const EncodedBlock> BlockEncodeCache::Find(const Key& key) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = index_.find(key);
  if (it == index_.end()) {
    ++stats_.misses;
    return nullptr;
  }
  ++stats_.hits;
  lru_.splice(lru_.begin(), lru_, it->second);
  return it->second->second;
}

std::shared_ptr<const EncodedBlock> BlockEncodeCache::Insert(
    const Key& key, std::shared_ptr<const EncodedBlock> value) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (auto it = index_.find(key); it != index_.end()) return it->second->second;
  const std::size_t bytes = value->payload.size() + sizeof(EncodedBlock) + 64;
  lru_.emplace_front(key, value);
  index_[key] = lru_.begin();
  stats_.bytes += bytes;
  // Evict the least recently used; the newest entry always stays (its caller holds it anyway).
  while (stats_.bytes > max_bytes_ && lru_.size() > 1) {
    const auto& last = lru_.back();
    stats_.bytes -= last.second->payload.size() + sizeof(EncodedBlock) + 64;
    index_.erase(last.first);
    lru_.pop_back();
    ++stats_.evictions;
  }
  stats_.entries = lru_.size();
  return value;
}

StatusOr<std::shared_ptr<const EncodedBlock>> BlockEncodeCache::FindOrEncode(
    const Key& key, const std::function<Status(EncodedBlock*)>& encode, bool* encoded_here) {
  *encoded_here = false;
  {
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      if (auto it = index_.find(key); it != index_.end()) {
        ++stats_.hits;
        lru_.splice(lru_.begin(), lru_, it->second);
        return it->second->second;
      }
      if (in_flight_.count(key) == 0) break;
      // Another caller is encoding it; if that fails (or its entry is evicted at once), the
      // loop finds neither and this caller encodes.
      encoded_cv_.wait(lock);
    }
    ++stats_.misses;
    in_flight_.insert(key);
  }
  auto fresh = std::make_shared<EncodedBlock>();
  const Status s = encode(fresh.get());
  std::shared_ptr<const EncodedBlock> stored;
  if (s.ok()) stored = Insert(key, std::move(fresh));
  {
    std::lock_guard<std::mutex> lock(mutex_);
    in_flight_.erase(key);
  }
  encoded_cv_.notify_all();
  if (!s.ok()) return s;
  *encoded_here = true;
  return stored;
}

BlockCacheStats BlockEncodeCache::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

Status EncodeBlock(const MapBlock& block, int level, const DeltaMapOptions& o,
                   codec::RegionCodec* codec, EncodedBlock* out) {
  const double voxel = BlockLevelVoxelM(level, o);
  const PointCloud* cloud = block.points.get();
  PointCloud sampled;
  if (level > 0) {
    FR_RETURN_IF_ERROR(foveation::VoxelGridDownsample(*block.points, voxel, &sampled));
    cloud = &sampled;
  }
  FR_RETURN_IF_ERROR(
      codec->Encode(*cloud, level > 0 ? voxel : o.level0_quantisation_voxel_m, &out->payload));
  out->points = static_cast<std::uint32_t>(cloud->size());
  out->voxel_size_m = static_cast<float>(voxel);
  return Status::Ok();
}

}  // namespace fr
