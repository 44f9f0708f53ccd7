#include "remote_server/streaming/map_blocks.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace fr {

BlockKey BlockKeyOf(const Eigen::Vector3f& p, double block_size_m) {
  BlockKey k;
  for (int a = 0; a < 3; ++a) {
    const double c = std::floor(p[a] / block_size_m);
    k[a] = static_cast<std::int32_t>(std::clamp(c, -1e9, 1e9));
  }
  return k;
}

std::size_t BlockSnapshot::points() const {
  std::size_t n = 0;
  for (const auto& b : blocks) n += b.points->size();
  return n;
}

const MapBlock* BlockSnapshot::Find(const BlockKey& key) const {
  auto it = std::lower_bound(blocks.begin(), blocks.end(), key,
                             [](const MapBlock& b, const BlockKey& k) { return b.key < k; });
  return it != blocks.end() && it->key == key ? &*it : nullptr;
}

Status BlockTrackerOptions::Validate() const {
  if (!(block_size_m >= 0.05 && block_size_m <= 10.0))
    return InvalidArgumentError("block size must be in [0.05, 10] m");
  if (!(change_fraction >= 0.0 && change_fraction < 1.0))
    return InvalidArgumentError("block change fraction must be in [0, 1)");
  if (!(move_threshold_m >= 0.0) || !(colour_threshold >= 0.0))
    return InvalidArgumentError("block change thresholds must be >= 0");
  return Status::Ok();
}

BlockTracker::BlockTracker(const BlockTrackerOptions& options) : options_(options) {}

std::shared_ptr<const BlockSnapshot> BlockTracker::Update(const PointCloud& map) {
  // Bin the points by block (the map holds up to a few million: one pass, index lists).
  std::unordered_map<BlockKey, std::vector<std::uint32_t>, BlockKeyHash> bins;
  bins.reserve(references_.size() + 16);
  for (std::uint32_t i = 0; i < map.size(); ++i) {
    if (!map.positions[i].allFinite()) continue;
    bins[BlockKeyOf(map.positions[i], options_.block_size_m)].push_back(i);
  }
  auto snapshot = std::make_shared<BlockSnapshot>();
  snapshot->sequence = ++sequence_;
  snapshot->block_size_m = options_.block_size_m;
  snapshot->blocks.reserve(bins.size());
  for (auto& [key, indices] : bins) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero(), colour = Eigen::Vector3d::Zero();
    for (std::uint32_t i : indices) {
      mean += map.positions[i].cast<double>();
      const Rgb8& c = map.colours_rgb[i];
      colour += Eigen::Vector3d(c[0], c[1], c[2]);
    }
    const double n = static_cast<double>(indices.size());
    mean /= n;
    colour /= n;
    Reference& ref = references_[key];
    const double allowed =
        std::max<double>(options_.change_fraction * ref.count, options_.min_changed_points);
    const bool changed = ref.version == 0 ||
                         std::abs(n - static_cast<double>(ref.count)) > allowed ||
                         (mean - ref.mean).norm() > options_.move_threshold_m ||
                         (colour - ref.colour).cwiseAbs().maxCoeff() > options_.colour_threshold;
    if (changed) {
      auto points = std::make_shared<PointCloud>();
      points->reserve(indices.size());
      const bool normals = map.has_normals(), radii = map.has_radii();
      MapBlock& b = ref.block;
      b.key = key;
      b.lo = b.hi = map.positions[indices.front()];
      for (std::uint32_t i : indices) {
        points->positions.push_back(map.positions[i]);
        points->colours_rgb.push_back(map.colours_rgb[i]);
        if (normals) points->normals.push_back(map.normals[i]);
        if (radii) points->radii_m.push_back(map.radii_m[i]);
        b.lo = b.lo.cwiseMin(map.positions[i]);
        b.hi = b.hi.cwiseMax(map.positions[i]);
      }
      ref.version += 1;
      ref.count = indices.size();
      ref.mean = mean;
      ref.colour = colour;
      b.version = ref.version;
      b.centroid = mean.cast<float>();
      b.points = std::move(points);
    }
    snapshot->blocks.push_back(ref.block);
  }
  // Blocks that emptied are gone; a block that reappears later starts a new version.
  for (auto it = references_.begin(); it != references_.end();) {
    if (bins.count(it->first) == 0) {
      it->second.count = 0;
      it->second.block.points.reset();
      // Keep the version counter so that a reappearing block never reuses a version.
      if (it->second.version == 0) {
        it = references_.erase(it);
        continue;
      }
      it->second.mean = Eigen::Vector3d::Constant(1e30);  // forces a bump when it returns
    }
    ++it;
  }
  std::sort(snapshot->blocks.begin(), snapshot->blocks.end(),
            [](const MapBlock& a, const MapBlock& b) { return a.key < b.key; });
  return snapshot;
}

}  // namespace fr
