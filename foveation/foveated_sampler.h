// FoveatedSampler: gaze-cone partition + MAR-scaled voxel sampling (thesis §3.2, Eq. 3.17–3.22),
// plus two readings beyond the thesis (docs/foveation.md):
//
//  * VoxelDistance::kFoveaCentroid (thesis): v0 = d0·tan(MAR0), d0 = |H − centroid(fovea)|, and
//    v_n = v0·MAR_n/MAR0 for every region;
//  * VoxelDistance::kPerRegionCentroid: v_n = d_n·tan(MAR0)·MAR_n/MAR0 with d_n the distance from
//    the eye to region n's own centroid (the thesis' single d0 under-samples near periphery and
//    over-samples far periphery);
//  * ConditionKind::kContinuous: no bands beyond the fovea; each point's target spacing
//    s(p) = |H − p|·tan(MAR(E(p))), realised on voxel levels v_base·2^L (v_base = v0). A point's
//    fractional level f = log2(s/v_base) is dithered between floor(f) and floor(f)+1, decided per
//    coarse voxel by a hash, so the expected density follows s(p) without steps.
//
// The fovea (region 0) is never touched. d0 fallback when the fovea is empty: the distance from
// the eye to the point with the smallest eccentricity (the best estimate of the gaze target G);
// with an empty cloud, FoveationOptions::fallback_distance_m.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "core/parallel_executor.h"
#include "core/point_cloud.h"
#include "core/status.h"
#include "foveation/acuity.h"
#include "foveation/condition.h"
#include "foveation/gaze.h"
#include "foveation/gaze_cone_partitioner.h"
#include "foveation/quality_ladder.h"

namespace fr::foveation {

enum class VoxelDistance { kFoveaCentroid, kPerRegionCentroid };
const char* VoxelDistanceToString(VoxelDistance d);
StatusOr<VoxelDistance> VoxelDistanceFromString(const std::string& s);  // "fovea" | "region"

struct FoveationOptions {
  AcuityModel acuity;
  // Which eccentricity stands for a band (default inner edge; see acuity.h).
  EccentricitySample eccentricity_sample = EccentricitySample::kInnerEdge;
  VoxelDistance voxel_distance = VoxelDistance::kFoveaCentroid;
  PartitionOptions partition;
  // d0 when the cloud has no point at all, metres. Default 1.0.
  double fallback_distance_m = 1.0;
  // Continuous mode: highest level (voxel v_base·2^max_level). Default 12.
  int continuous_max_level = 12;
  // The quality ladder of adaptive (`auto`) conditions.
  QualityLadderOptions ladder;
  Status Validate() const;
};

// One region of a foveated frame.
struct RegionCloud {
  int index = 0;
  double eccentricity_lo_deg = 0.0, eccentricity_hi_deg = 0.0;
  double voxel_size_m = 0.0;   // 0 = untouched (fovea, FREF)
  double keep_fraction = 1.0;  // adaptive conditions: share of the voxels kept (quality ladder)
  std::size_t points_in = 0;   // before sampling
  PointCloud cloud;            // after sampling
};

struct FoveatedFrame {
  std::vector<RegionCloud> regions;
  double d0_m = 0.0;  // eye to fovea centroid (or the fallback)
  bool d0_is_fallback = false;
  double v0_m = 0.0;  // d0·tan(MAR0)
  double partition_ms = 0.0;
  double sampling_ms = 0.0;
  // Adaptive conditions: the ladder's quality factor and stage this frame was made with.
  double quality = 1.0;
  QualityStage stage = QualityStage::kBase;
  std::size_t points_in() const;
  std::size_t points_out() const;
};

// One region of an adaptive frame as the planner sees it, after the partition and before any
// sampling.
struct RegionPlan {
  int region = 0;
  std::size_t points_in = 0;
  double base_voxel_m = 0.0;  // the base condition's voxel; the fovea's acuity size v0 for r = 0
  double distance_m = 0.0;    // eye to the region's points (its voxel-size distance)
};

// Chooses an adaptive frame's quality factor (the server's rate controller implements it).
class QualityPlanner {
 public:
  virtual ~QualityPlanner() = default;
  virtual double ChooseQuality(const std::vector<RegionPlan>& regions,
                               const QualityLadder& ladder) = 0;
};

// A planner that always picks one quality (benchmarks re-encoding a streamed frame).
class FixedQualityPlanner : public QualityPlanner {
 public:
  explicit FixedQualityPlanner(double quality) : quality_(quality) {}
  double ChooseQuality(const std::vector<RegionPlan>&, const QualityLadder&) override {
    return quality_;
  }

 private:
  double quality_;
};

class FoveatedSampler {
 public:
  // `executor` (not owned, may be null) must outlive the sampler. Options must be valid.
  explicit FoveatedSampler(const FoveationOptions& options, ParallelExecutor* executor = nullptr);
  ~FoveatedSampler();

  const FoveationOptions& options() const { return options_; }

  // Foveates `cloud` (world frame) for `gaze` under `condition` into `out`, reusing its buffers.
  // An adaptive condition asks `planner` for its quality factor (null: quality 1).
  // Not thread-safe: one sampler per pipeline thread.
  void Run(const PointCloud& cloud, const Gaze& gaze, const Condition& condition,
           FoveatedFrame* out, QualityPlanner* planner = nullptr);

  // Per-object foveation (Algorithm 2): `d0_m` > 0 fixes the fovea distance (the whole scene's,
  // so that every object's voxels follow one acuity chain); `allow_fovea` false moves the points
  // the fovea cone holds into the parafovea region (a background object never takes fovea
  // density). Banded conditions only; others behave as Run().
  struct ObjectOverrides {
    double d0_m = 0.0;
    bool allow_fovea = true;
  };
  void RunObject(const PointCloud& cloud, const Gaze& gaze, const Condition& condition,
                 const ObjectOverrides& overrides, FoveatedFrame* out);

  // d0 of `cloud` for `gaze` (the fovea-centroid rule with its fallback), without sampling.
  double FoveaDistanceM(const PointCloud& cloud, const Gaze& gaze);
  // d0 of the union of `clouds` (an object layer's clouds), as FoveaDistanceM of their
  // concatenation gives it, without making the concatenation.
  double FoveaDistanceM(const std::vector<const PointCloud*>& clouds, const Gaze& gaze);

  // The voxel size of banded region `region` for a fovea distance d0 (thesis chain, Eq. 3.21).
  double BandVoxelSizeM(const Condition& condition, int region, double d0_m) const;

 private:
  struct Scratch;
  void RunBanded(const PointCloud& cloud, const Gaze& gaze, const Condition& c, FoveatedFrame* out,
                 const ObjectOverrides* overrides = nullptr, QualityPlanner* planner = nullptr);
  void RunContinuous(const PointCloud& cloud, const Gaze& gaze, const Condition& c,
                     FoveatedFrame* out);
  // Groups point indices by scratch labels (< groups; larger = culled) into scratch order /
  // offsets, with each group's centroid and bounding box; parallel when an executor is set.
  void GroupByLabel(const PointCloud& cloud, int groups);
  // Adaptive conditions: asks the planner for the quality factor and applies the ladder to the
  // regions' voxel sizes and keep fractions.
  void ApplyQualityLadder(QualityPlanner* planner, FoveatedFrame* out) const;
  // Keeps the share `keep` of `cloud`'s points, chosen per world-aligned cell of `voxel_m`.
  static void KeepVoxelFraction(double voxel_m, double keep, PointCloud* cloud);
  // d0 from group 0 (the fovea), or the documented fallback.
  double FoveaDistance(const PointCloud& cloud, const Gaze& gaze, bool* is_fallback) const;
  // Voxelises group `group` into `out`; the grid starts at `origin` when given, else at the
  // group's bounding-box minimum.
  void VoxelizeGroup(const PointCloud& cloud, int group, double voxel_m,
                     const Eigen::Vector3f* origin, PointCloud* out);

  FoveationOptions options_;
  ParallelExecutor* executor_;
  GazeConePartitioner partitioner_;
  std::unique_ptr<Scratch> scratch_;
};

}  // namespace fr::foveation
