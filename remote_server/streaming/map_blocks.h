// The streamed map in world-aligned blocks (delta map streaming, docs/delta_streaming.md).
//
// BlockTracker cuts each frame's map cloud into cubes of `block_size_m` and gives every block a
// version that bumps only when the block changed beyond a threshold since its current version:
// points added or removed, the points' mean moved, the mean colour changed. A block whose change
// stays below the thresholds keeps its version *and its points* (the snapshot shares them with the
// previous one), so an encoding of (block, level, version) is the same whenever and for whomever
// it is made. No I/O; not thread-safe (the scene producer's thread owns it); snapshots are
// immutable and shared by every client pipeline.
#pragma once

#include <array>
#include <bitset>
#include <cstdint>
#include <functional>
#include <memory>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/camera_intrinsics.h"
#include "core/parallel_executor.h"
#include "core/point_cloud.h"
#include "core/sample_spacing.h"
#include "core/status.h"

namespace fr {

using BlockKey = std::array<std::int32_t, 3>;  // floor(position / block size) per axis

struct BlockKeyHash {
  std::size_t operator()(const BlockKey& k) const {
    std::uint64_t h = static_cast<std::uint32_t>(k[0]);
    h = h * 0x9E3779B97F4A7C15ull ^ static_cast<std::uint32_t>(k[1]);
    h = h * 0x9E3779B97F4A7C15ull ^ static_cast<std::uint32_t>(k[2]);
    return static_cast<std::size_t>(h ^ (h >> 29));
  }
};

struct MapBlock {
  BlockKey key{};
  std::uint32_t version = 0;                                                   // 1 when first seen
  std::shared_ptr<const PointCloud> points;                                    // as of `version`
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();                          // of `points`
  Eigen::Vector3f lo = Eigen::Vector3f::Zero(), hi = Eigen::Vector3f::Zero();  // their bounds
  // Raw mode: the spacing of the capture `points` came from (the frame of `version`); map
  // mode: none.
  CaptureSpacing capture_spacing;
};

struct BlockSnapshot {
  std::uint64_t sequence = 0;  // 1, 2, 3, ... per tracker update
  double block_size_m = 0.25;
  std::vector<MapBlock> blocks;  // sorted by key
  std::size_t points() const;
  // The block with `key`, or null.
  const MapBlock* Find(const BlockKey& key) const;
};

// What the point-count test of a block's version counts. kPoints: its points (map mode: fusion
// adds surfels where the surface is seen closer or longer, and the fovea streams them all).
// kCoverage: the cells of a 16³ grid over the block that hold a point — the surface's extent,
// blind to the sampling density, which in raw mode changes with every step of the camera
// (distance, angle) while the surface does not (docs/delta_streaming.md, raw mode). The number
// of cells, not the set: which border cells hold a sample flips from frame to frame as the
// samples shift (comparing the sets re-sent more than the region stream on ICL-NUIM).
enum class BlockChangeMeasure { kPoints, kCoverage };
enum class BlockGridPhase { kZero, kAuto };
inline constexpr int kCoverageCellsPerAxis = 16;
using BlockCells =
    std::bitset<kCoverageCellsPerAxis * kCoverageCellsPerAxis * kCoverageCellsPerAxis>;

// The camera that captured a raw frame, to tell a block that left the view from one that
// changed: the cells of a block's version that this camera could not see (outside its image or
// its depth range) are not compared. Pinhole projection of the cells' centres (a lens's
// distortion moves the image border by a pixel or two: a border cell either way).
struct CaptureView {
  Eigen::Isometry3f T_camera_world = Eigen::Isometry3f::Identity();
  CameraIntrinsics intrinsics;
  float min_depth_m = 0.0f, max_depth_m = 1e9f;
  CaptureSpacing spacing;  // how far apart its samples are (MapBlock::capture_spacing)
};

struct BlockTrackerOptions {
  // 0.25 m: the fewest bytes on ICL-NUIM, 7-Scenes and the synthetic room of 0.25 / 0.5 / 1 m
  // (a change re-sends less; docs/delta_streaming.md, the block-size sweep).
  double block_size_m = 0.25;
  // A block's version bumps when, against the points of its current version, the point count
  // changed by more than max(change_fraction · n, min_changed_points), the mean position moved
  // more than move_threshold_m, or a mean colour channel changed more than colour_threshold.
  // (With kCoverage, "point count" reads "occupied cell count".)
  BlockChangeMeasure measure = BlockChangeMeasure::kPoints;
  double change_fraction = 0.05;
  std::size_t min_changed_points = 8;
  double move_threshold_m = 0.005;
  double colour_threshold = 6.0;
  // kCoverage with a CaptureView: a block whose version has cells outside the view is compared
  // on the part in view only, cell by cell (docs/delta_streaming.md §5, "Blocks at the edge of
  // the view"); off: every block is compared whole, as if the camera saw all of it.
  bool view_aware = true;
  // Where the grid's block faces lie: kAuto shifts the grid, once, on each axis so that its
  // faces lie where the first frame has the fewest points (ChooseBlockGridOffset); kZero keeps
  // them at multiples of block_size_m. A surface lying on a face is cut into two blocks whose
  // shares of its samples swap with the sensor's noise, which re-sends both every frame
  // (docs/delta_streaming.md §5, "Where the block faces lie").
  BlockGridPhase grid_phase = BlockGridPhase::kAuto;
  Status Validate() const;
};

// The offset o ∈ [0, b)³ (b = block_size_m, in steps of b/64) of a block grid whose faces are
// the planes x_a = o_a + k·b: on each axis, of the 64 candidate phases, the one with the fewest
// of `cloud`'s points within one coverage cell (b/16) of a face; ties go to the smallest offset.
// Zero for an empty cloud.
Eigen::Vector3f ChooseBlockGridOffset(const PointCloud& cloud, double block_size_m);

class BlockTracker {
 public:
  // `pool` (not owned; null: the calling thread alone) splits the binning and the copies of
  // the changed blocks; the result does not depend on its size.
  explicit BlockTracker(const BlockTrackerOptions& options = {}, ParallelExecutor* pool = nullptr);
  // The blocks of `map` (world frame); blocks no longer present are gone from the snapshot.
  // `view` (may be null): the camera that captured `map`, for options().view_aware.
  std::shared_ptr<const BlockSnapshot> Update(const PointCloud& map,
                                              const CaptureView* view = nullptr);
  const BlockTrackerOptions& options() const { return options_; }
  // The grid's offset (ChooseBlockGridOffset; zero until the first non-empty frame with kAuto,
  // then fixed) and the block that holds `p` on it.
  const Eigen::Vector3f& grid_offset_m() const { return grid_offset_m_; }
  BlockKey KeyOf(const Eigen::Vector3f& p) const;

 private:
  struct Reference {
    std::uint32_t version = 0;
    std::size_t measured = 0;  // points or occupied cells (options_.measure)
    // kCoverage: the previous frame's measure, mean and mean colour, and the running means of
    // their changes.
    bool seen = false;
    std::size_t last_measured = 0;
    Eigen::Vector3d last_mean = Eigen::Vector3d::Zero();
    Eigen::Vector3d last_colour = Eigen::Vector3d::Zero();
    double jitter_measured = 0.0, jitter_mean_m = 0.0, jitter_colour = 0.0;
    bool last_whole = false;  // the previous frame saw every cell of the version
    BlockCells cells;         // kCoverage: the version's occupied cells
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    Eigen::Vector3d colour = Eigen::Vector3d::Zero();
    MapBlock block;
  };
  BlockTrackerOptions options_;
  ParallelExecutor* pool_;
  std::unordered_map<BlockKey, Reference, BlockKeyHash> references_;
  std::uint64_t sequence_ = 0;
  bool grid_chosen_ = false;
  Eigen::Vector3f grid_offset_m_ = Eigen::Vector3f::Zero();
  std::vector<std::uint32_t> slot_per_point_;  // scratch: each point's bin
};

// The block that holds `p` on the grid with faces at multiples of `block_size_m`, shifted by
// `grid_offset_m`.
BlockKey BlockKeyOf(const Eigen::Vector3f& p, double block_size_m,
                    const Eigen::Vector3f& grid_offset_m = Eigen::Vector3f::Zero());

}  // namespace fr
