// GazeConePartitioner: Algorithm 1 of the thesis (Eq. 3.16). Every point P gets the index of the
// first cone (half-angle bounds_deg[i], apex at the eye H, axis the gaze ray) that contains it.
//
// Equivalent form used here: with v = P - H and d_vi = v·L (distance along the ray), P is inside
// cone i iff d_vi > 0 and |v × L|² <= tan²(e_i)·d_vi², i.e. the perpendicular distance
// d = |HP × HG| / |HG| is at most r_i = tan(e_i)·d_vi. A point exactly on a bound belongs to the
// inner region. Points beyond the last bound go to the last ("rest") region.
//
// Points behind the eye (d_vi <= 0) and the eye position itself lie in no cone. Default: they go
// to the rest region (they are far outside the field of view, and a head turn brings them back
// without a stream gap); OutsidePolicy::kCull marks them kCulled instead.
#pragma once

#include <cstdint>
#include <vector>

#include "core/parallel_executor.h"
#include "core/point_cloud.h"
#include "core/status.h"
#include "foveation/gaze.h"

namespace fr::foveation {

enum class OutsidePolicy { kRestRegion, kCull };

inline constexpr std::uint8_t kCulled = 255;

struct PartitionOptions {
  OutsidePolicy behind_eye = OutsidePolicy::kRestRegion;
  // Also cull points beyond the last bound instead of keeping them in the rest region.
  bool cull_beyond_last_bound = false;
  Status Validate() const;
};

class GazeConePartitioner {
 public:
  // `executor` (not owned, may be null = single-threaded) must outlive the partitioner.
  explicit GazeConePartitioner(ParallelExecutor* executor = nullptr) : executor_(executor) {}

  // Writes one label per point into `labels` (resized; no allocation once warmed up): the region
  // index 0..bounds.size(), or kCulled. `bounds_deg` increasing, in (0, 90), at most 32.
  // `gaze.direction` must be unit length. `counts` (optional) receives points per region,
  // size bounds.size() + 1.
  void Partition(const PointCloud& cloud, const Gaze& gaze, const std::vector<double>& bounds_deg,
                 const PartitionOptions& options, std::vector<std::uint8_t>* labels,
                 std::vector<std::size_t>* counts = nullptr) const;

 private:
  ParallelExecutor* executor_;
};

// The bounds a frame is partitioned with when its gaze is uncertain by `uncertainty_deg`: the
// first `widened` bounds (fovea, parafovea) move out by the uncertainty, and every later bound
// stays at least as far out as the one before it (so the bounds stay increasing, below 89°).
std::vector<double> WidenedBoundsDeg(const std::vector<double>& bounds_deg, double uncertainty_deg,
                                     int widened = 2);

// The angle in degrees between the gaze ray and H→P (180 for the eye position itself).
double EccentricityDeg(const Gaze& gaze, const Eigen::Vector3f& p);

}  // namespace fr::foveation
