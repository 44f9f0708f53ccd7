#include "remote_server/streaming/map_blocks.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

#include "core/camera_geometry.h"

namespace fr {

namespace {

// A point's cell on the grid of kCoverageCellsPerAxis (16) cells per block edge; its block is
// the cell index divided by 16 (rounded down: an arithmetic shift), its cell in the block the
// remainder (the low four bits). One multiply and floor per axis: BlockTracker::Update bins every
// point of every frame with it (a division per axis cost 10 % of the server's CPU with one
// raw-mode client, perf).
static_assert(kCoverageCellsPerAxis == 16, "GridCellOf's shifts assume 16 cells per axis");
using GridCell = std::array<std::int32_t, 3>;

inline GridCell GridCellOf(const Eigen::Vector3f& p, float cells_per_m,
                           const Eigen::Vector3f& offset_m) {
  GridCell g;
  for (int a = 0; a < 3; ++a) {
    // ±2^30 cells: beyond any scene (a 0.25 m block: ±16,000 km) and safe to shift.
    g[a] = static_cast<std::int32_t>(
        std::clamp(std::floor((p[a] - offset_m[a]) * cells_per_m), -1.0e9f, 1.0e9f));
  }
  return g;
}

// The running mean of a raw block's frame-to-frame differences forgets at this rate (about ten
// frames), and a change must exceed this multiple of it: for Gaussian noise of deviation σ the
// mean absolute difference of two frames is 2σ/√π ≈ 1.13σ, so 3 of it is 3.4σ — the difference
// of a frame and its version (√2·σ) passes it about 1.6 % of the time.
constexpr double kJitterRate = 0.1;
constexpr double kJitterMultiple = 3.0;

inline BlockKey BlockOfCell(const GridCell& g) { return {g[0] >> 4, g[1] >> 4, g[2] >> 4}; }

// A block's cells grown by one cell in every direction (its 3×3×3 dilation), one axis after the
// other; a cell's index is (x << 8) | (y << 4) | z, so a shift along z or y must not carry a
// cell into the next row (masked) and one along x drops off the bitset's ends by itself.
BlockCells Dilate(const BlockCells& b) {
  struct Masks {
    BlockCells not_z_last, not_z_first, not_y_last, not_y_first;
  };
  static const Masks m = [] {
    Masks k;
    for (std::size_t c = 0; c < k.not_z_last.size(); ++c) {
      const std::size_t y = (c >> 4) & 15, z = c & 15;
      k.not_z_last[c] = z != 15;
      k.not_z_first[c] = z != 0;
      k.not_y_last[c] = y != 15;
      k.not_y_first[c] = y != 0;
    }
    return k;
  }();
  BlockCells d = b | ((b & m.not_z_last) << 1) | ((b & m.not_z_first) >> 1);
  d |= ((d & m.not_y_last) << 16) | ((d & m.not_y_first) >> 16);
  d |= (d << 256) | (d >> 256);
  return d;
}

// The cells of `cells` (of block `key`, cells of `cell_m`, on the grid shifted by `offset_m`)
// whose centres `view` sees: within its depth range and projecting inside its image.
BlockCells CellsInView(const BlockKey& key, const BlockCells& cells, float cell_m,
                       const Eigen::Vector3f& offset_m, const CaptureView& view) {
  BlockCells out;
  const PinholeProjection camera(view.intrinsics);
  const float w = static_cast<float>(view.intrinsics.width) - 0.5f;
  const float h = static_cast<float>(view.intrinsics.height) - 0.5f;
  const Eigen::Vector3f origin(static_cast<float>(key[0]) * 16.0f,
                               static_cast<float>(key[1]) * 16.0f,
                               static_cast<float>(key[2]) * 16.0f);
  // (_Find_first/_Find_next: libstdc++'s set-bit walk, the standard library on this platform.)
  for (std::size_t c = cells._Find_first(); c < cells.size(); c = cells._Find_next(c)) {
    const Eigen::Vector3f g(static_cast<float>(c >> 8) + 0.5f,
                            static_cast<float>((c >> 4) & 15) + 0.5f,
                            static_cast<float>(c & 15) + 0.5f);
    const Eigen::Vector3f p = view.T_camera_world * ((origin + g) * cell_m + offset_m);
    if (!(p.z() > view.min_depth_m) || p.z() > view.max_depth_m) continue;
    const Eigen::Vector2f px = camera.Project(p);
    if (px.x() >= -0.5f && px.y() >= -0.5f && px.x() < w && px.y() < h) out.set(c);
  }
  return out;
}

inline std::size_t CellInBlock(const GridCell& g) {
  return static_cast<std::size_t>(((g[0] & 15) << 8) | ((g[1] & 15) << 4) | (g[2] & 15));
}

}  // namespace

BlockKey BlockKeyOf(const Eigen::Vector3f& p, double block_size_m,
                    const Eigen::Vector3f& grid_offset_m) {
  return BlockOfCell(
      GridCellOf(p, static_cast<float>(kCoverageCellsPerAxis / block_size_m), grid_offset_m));
}

Eigen::Vector3f ChooseBlockGridOffset(const PointCloud& cloud, double block_size_m) {
  // A histogram of each axis's coordinate modulo the block size, in 64 bins (4 per coverage
  // cell); a candidate face at bin k is charged the points within one cell of it (the bins
  // k−4 … k+3, cyclically: [k·s − b/16, k·s + b/16) for bins of s = b/64).
  constexpr int kBins = 64, kHalfWindow = kBins / kCoverageCellsPerAxis;
  std::array<std::array<std::size_t, kBins>, 3> histogram{};
  for (const Eigen::Vector3f& p : cloud.positions) {
    if (!p.allFinite()) continue;
    for (int a = 0; a < 3; ++a) {
      const double phase = static_cast<double>(p[a]) / block_size_m;
      const double frac = phase - std::floor(phase);  // [0, 1]; 1 only by rounding
      const int bin = std::min(kBins - 1, static_cast<int>(frac * kBins));
      ++histogram[a][bin];
    }
  }
  Eigen::Vector3f offset = Eigen::Vector3f::Zero();
  for (int a = 0; a < 3; ++a) {
    std::size_t best = std::numeric_limits<std::size_t>::max();
    for (int k = 0; k < kBins; ++k) {
      std::size_t near_face = 0;
      for (int j = -kHalfWindow; j < kHalfWindow; ++j)
        near_face += histogram[a][static_cast<std::size_t>((k + j + kBins) % kBins)];
      if (near_face < best) {
        best = near_face;
        offset[a] = static_cast<float>(block_size_m * k / kBins);
      }
    }
  }
  return offset;
}

BlockKey BlockTracker::KeyOf(const Eigen::Vector3f& p) const {
  return BlockKeyOf(p, options_.block_size_m, grid_offset_m_);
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

BlockTracker::BlockTracker(const BlockTrackerOptions& options, ParallelExecutor* pool)
    : options_(options), pool_(pool) {}

std::shared_ptr<const BlockSnapshot> BlockTracker::Update(const PointCloud& map,
                                                          const CaptureView* view) {
  // Bin the points by block in two linear passes: a slot per point, then each slot's sums. Points
  // arrive in image or map order, so consecutive points mostly share a block and the hash map
  // (one entry per block, a few hundred) is consulted only when the key changes. This replaced
  // a map of per-block index vectors that cost ~17 % of the server's CPU with 8 raw-mode clients
  // (perf, scripts/many-clients.sh; docs/delta_streaming.md). The points are binned in
  // kBinChunks ranges (in parallel with a pool), whose bins are merged in range order: the same
  // sums, hence the same versions, whatever the number of workers (BM_BlockTrackerUpdate/
  // coverage:1, one run: 8.31 ms alone, 5.80 ms with the two-core pool).
  struct Bin {
    BlockKey key{};
    std::size_t count = 0;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero(), colour = Eigen::Vector3d::Zero();
    std::size_t measured() const { return cells != nullptr ? cells->count() : count; }
    std::unique_ptr<BlockCells> cells;  // kCoverage: the occupied cells
  };
  constexpr std::size_t kBinChunks = 8;
  if (!grid_chosen_ && options_.grid_phase == BlockGridPhase::kAuto && !map.empty()) {
    // Once: every version is keyed to the grid (a later shift would re-key every block).
    grid_offset_m_ = ChooseBlockGridOffset(map, options_.block_size_m);
    grid_chosen_ = true;
  }
  const Eigen::Vector3f offset_m = grid_offset_m_;
  const bool coverage = options_.measure == BlockChangeMeasure::kCoverage;
  const float cells_per_m = static_cast<float>(kCoverageCellsPerAxis / options_.block_size_m);
  constexpr std::uint32_t kNoSlot = 0xFFFFFFFFu;
  slot_per_point_.assign(map.size(), kNoSlot);
  std::vector<std::vector<Bin>> chunk_bins(kBinChunks);
  const auto bin_range = [&](std::size_t chunk, std::size_t begin, std::size_t end) {
    std::vector<Bin>& local = chunk_bins[chunk];
    std::unordered_map<BlockKey, std::uint32_t, BlockKeyHash> local_slot;
    BlockKey last_key{};
    std::uint32_t last_slot = kNoSlot;
    for (std::size_t i = begin; i < end; ++i) {
      const Eigen::Vector3f& p = map.positions[i];
      if (!p.allFinite()) continue;
      const GridCell g = GridCellOf(p, cells_per_m, offset_m);
      const BlockKey key = BlockOfCell(g);
      if (last_slot == kNoSlot || key != last_key) {
        auto [it, inserted] = local_slot.try_emplace(key, static_cast<std::uint32_t>(local.size()));
        if (inserted) {
          Bin& b = local.emplace_back();
          b.key = key;
          if (coverage) b.cells = std::make_unique<BlockCells>();
        }
        last_key = key;
        last_slot = it->second;
      }
      slot_per_point_[i] = last_slot;
      Bin& b = local[last_slot];
      ++b.count;
      b.sum += p.cast<double>();
      const Rgb8& c = map.colours_rgb[i];
      b.colour += Eigen::Vector3d(c[0], c[1], c[2]);
      if (coverage) b.cells->set(CellInBlock(g));
    }
  };
  if (pool_ != nullptr) {
    pool_->RunChunks(map.size(), kBinChunks, bin_range);
  } else {
    for (std::size_t c = 0; c < kBinChunks; ++c)
      bin_range(c, map.size() * c / kBinChunks, map.size() * (c + 1) / kBinChunks);
  }
  // Merge the ranges' bins in range order; each range's slots map to the merged ones.
  std::vector<Bin> bins;
  std::unordered_map<BlockKey, std::uint32_t, BlockKeyHash> slot_of;
  slot_of.reserve(references_.size() + 16);
  std::vector<std::vector<std::uint32_t>> merged_slot(kBinChunks);
  for (std::size_t c = 0; c < kBinChunks; ++c) {
    merged_slot[c].resize(chunk_bins[c].size());
    for (std::size_t l = 0; l < chunk_bins[c].size(); ++l) {
      Bin& from = chunk_bins[c][l];
      auto [it, inserted] = slot_of.try_emplace(from.key, static_cast<std::uint32_t>(bins.size()));
      merged_slot[c][l] = it->second;
      if (inserted) {
        bins.push_back(std::move(from));
        continue;
      }
      Bin& to = bins[it->second];
      to.count += from.count;
      to.sum += from.sum;
      to.colour += from.colour;
      if (coverage) *to.cells |= *from.cells;
    }
  }
  const auto relabel = [&](std::size_t chunk, std::size_t begin, std::size_t end) {
    const std::vector<std::uint32_t>& to = merged_slot[chunk];
    for (std::size_t i = begin; i < end; ++i) {
      if (slot_per_point_[i] != kNoSlot) slot_per_point_[i] = to[slot_per_point_[i]];
    }
  };
  if (pool_ != nullptr) {
    pool_->RunChunks(map.size(), kBinChunks, relabel);
  } else {
    for (std::size_t c = 0; c < kBinChunks; ++c)
      relabel(c, map.size() * c / kBinChunks, map.size() * (c + 1) / kBinChunks);
  }
  // Which bins start a new version, and their point clouds (sized before the scatter pass).
  std::vector<std::shared_ptr<PointCloud>> fresh(bins.size());
  std::vector<Reference*> ref_of(bins.size());  // element addresses of a hash map are stable
  const bool normals = map.has_normals(), radii = map.has_radii();
  const CaptureView* in_view = coverage && options_.view_aware ? view : nullptr;
  const float cell_m = static_cast<float>(options_.block_size_m / kCoverageCellsPerAxis);
  for (std::size_t s = 0; s < bins.size(); ++s) {
    const Bin& bin = bins[s];
    const double n = static_cast<double>(bin.count);
    const Eigen::Vector3d mean = bin.sum / n, colour = bin.colour / n;
    Reference& ref = references_[bin.key];
    ref_of[s] = &ref;
    double allowed =
        std::max<double>(options_.change_fraction * ref.measured, options_.min_changed_points);
    double move_allowed = options_.move_threshold_m;
    double colour_allowed = options_.colour_threshold;
    // Whether the camera saw every cell of the version; if not, the cells it saw.
    bool whole = true;
    BlockCells seen;
    if (in_view != nullptr && ref.version > 0) {
      seen = CellsInView(bin.key, ref.cells, cell_m, offset_m, *in_view);
      whole = seen == ref.cells;
    }
    if (coverage) {
      // A noisy sensor moves a block's cell count, mean and mean colour from frame to frame
      // while its surface stays (the colour: other pixels of a textured surface fall into the
      // block as the view shifts, and the camera's exposure breathes): only a change beyond
      // kJitterMultiple times that jitter (a running mean of the frame-to-frame differences)
      // is the surface's.
      // (Learnt from frames that saw the whole block only: one cut by the view's edge moves
      // its mean and count by the cut, not by noise.)
      if (ref.seen && ref.last_whole && whole) {
        const double d_measured =
            std::abs(static_cast<double>(bin.measured()) - static_cast<double>(ref.last_measured));
        const double d_mean = (mean - ref.last_mean).norm();
        const double d_colour = (colour - ref.last_colour).cwiseAbs().maxCoeff();
        ref.jitter_measured += kJitterRate * (d_measured - ref.jitter_measured);
        ref.jitter_mean_m += kJitterRate * (d_mean - ref.jitter_mean_m);
        ref.jitter_colour += kJitterRate * (d_colour - ref.jitter_colour);
      }
      ref.seen = true;
      ref.last_whole = whole;
      ref.last_measured = bin.measured();
      ref.last_mean = mean;
      ref.last_colour = colour;
      allowed = std::max(allowed, kJitterMultiple * ref.jitter_measured);
      move_allowed = std::max(move_allowed, kJitterMultiple * ref.jitter_mean_m);
      colour_allowed = std::max(colour_allowed, kJitterMultiple * ref.jitter_colour);
    }
    bool changed;
    if (whole) {
      const double difference =
          std::abs(static_cast<double>(bin.measured()) - static_cast<double>(ref.measured));
      changed = ref.version == 0 || difference > allowed ||
                (mean - ref.mean).norm() > move_allowed ||
                (colour - ref.colour).cwiseAbs().maxCoeff() > colour_allowed;
    } else {
      // Part of the version lies outside the view, so the frame's count, mean and colour differ
      // from the version's by the cut. Compare the part in view, cell by cell: cells seen now
      // that the version has not within a cell's distance (a surface appeared or moved in), and
      // cells of the version in view that are not seen within a cell's distance (one vanished or
      // moved out). The one-cell tolerance absorbs the samples' shift between frames.
      const std::size_t appeared = (*bin.cells & ~Dilate(seen)).count();
      const std::size_t vanished = (seen & ~Dilate(*bin.cells)).count();
      changed = static_cast<double>(appeared + vanished) >
                std::max<double>(options_.change_fraction * static_cast<double>(seen.count()),
                                 options_.min_changed_points);
    }
    if (!changed) continue;
    auto points = std::make_shared<PointCloud>();
    points->reserve(bin.count);
    fresh[s] = points;
    ref.version += 1;
    ref.measured = bin.measured();
    if (coverage) ref.cells = *bin.cells;
    ref.mean = mean;
    ref.colour = colour;
    MapBlock& b = ref.block;
    b.key = bin.key;
    b.version = ref.version;
    b.centroid = mean.cast<float>();
    b.capture_spacing = view != nullptr ? view->spacing : CaptureSpacing{};
    b.lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::max());
    b.hi = -b.lo;  // the scatter pass below bounds the points
  }
  // The copies: each worker walks every point and copies those of its share of the blocks
  // (slot mod the group count), so that no two write to one block.
  const std::size_t groups = pool_ != nullptr ? pool_->workers() : 1;
  const auto copy_group = [&](std::size_t, std::size_t group_begin, std::size_t group_end) {
    for (std::uint32_t i = 0; i < map.size(); ++i) {
      const std::uint32_t s = slot_per_point_[i];
      if (s == kNoSlot || fresh[s] == nullptr) continue;
      const std::size_t group = s % groups;
      if (group < group_begin || group >= group_end) continue;
      PointCloud& to = *fresh[s];
      MapBlock& b = ref_of[s]->block;
      b.lo = b.lo.cwiseMin(map.positions[i]);
      b.hi = b.hi.cwiseMax(map.positions[i]);
      to.positions.push_back(map.positions[i]);
      to.colours_rgb.push_back(map.colours_rgb[i]);
      if (normals) to.normals.push_back(map.normals[i]);
      if (radii) to.radii_m.push_back(map.radii_m[i]);
    }
  };
  if (pool_ != nullptr && groups > 1) {
    pool_->RunChunks(groups, groups, copy_group);
  } else {
    copy_group(0, 0, groups);
  }
  auto snapshot = std::make_shared<BlockSnapshot>();
  snapshot->sequence = ++sequence_;
  snapshot->block_size_m = options_.block_size_m;
  snapshot->blocks.reserve(bins.size());
  for (std::size_t s = 0; s < bins.size(); ++s) {
    Reference& ref = *ref_of[s];
    if (fresh[s] != nullptr) ref.block.points = std::move(fresh[s]);
    snapshot->blocks.push_back(ref.block);
  }
  // Blocks that emptied are gone; a block that reappears later starts a new version.
  for (auto it = references_.begin(); it != references_.end();) {
    if (slot_of.count(it->first) == 0) {
      it->second.measured = 0;
      it->second.seen = false;   // its jitter is learnt afresh when it returns
      it->second.cells.reset();  // (and it is compared whole: see the mean below)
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
