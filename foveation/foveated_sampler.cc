#include "foveation/foveated_sampler.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>

#include "core/clock.h"
#include "core/visual_field.h"
#include "foveation/internal/parallel_min_points.h"
#include "foveation/internal/voxel_accumulator.h"

namespace fr::foveation {
namespace {

constexpr double kMaxVoxelsPerAxis = 2'000'000.0;  // below the accumulator's 2^21 key range

void CopyPoints(const PointCloud& in, const std::vector<std::uint32_t>& idx, std::size_t begin,
                std::size_t end, PointCloud* out) {
  out->clear();
  const std::size_t n = end - begin;
  out->positions.resize(n);
  out->colours_rgb.resize(n);
  if (in.has_normals()) out->normals.resize(n);
  if (in.has_radii()) out->radii_m.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint32_t i = idx[begin + k];
    out->positions[k] = in.positions[i];
    out->colours_rgb[k] = in.colours_rgb[i];
    if (in.has_normals()) out->normals[k] = in.normals[i];
    if (in.has_radii()) out->radii_m[k] = in.radii_m[i];
  }
}

std::uint64_t HashCell(std::int64_t x, std::int64_t y, std::int64_t z, int level) {
  std::uint64_t h = static_cast<std::uint64_t>(x) * 0x9E3779B97F4A7C15ull;
  h ^= static_cast<std::uint64_t>(y) * 0xC2B2AE3D27D4EB4Full + (h << 6) + (h >> 2);
  h ^= static_cast<std::uint64_t>(z) * 0x165667B19E3779F9ull + (h << 6) + (h >> 2);
  h ^= static_cast<std::uint64_t>(level) * 0x27D4EB2F165667C5ull;
  h ^= h >> 31;
  h *= 0xff51afd7ed558ccdull;
  h ^= h >> 29;
  return h;
}

// atan2 for y >= 0 with |error| < 2.1e-4 rad (odd polynomial on [0, 1] after octant
// reduction). The continuous mode calls it per point, where std::atan2 dominated the kernel
// (bench/foveation_bench BM_Foveate/continuous); the MAR it feeds moves by slope x error
// = 4.6e-6 rad, 1.6 % of MAR0, far below the factor-2 level spacing.
float FastAtan2NonNegY(float y, float x) {
  const float ax = std::abs(x);
  const bool swap = y > ax;
  const float a = swap ? ax / y : (ax > 0.0f ? y / ax : 0.0f);
  const float s = a * a;
  float r = ((-0.0464964749f * s + 0.15931422f) * s - 0.327622764f) * s * a + a;
  if (swap) r = 1.57079637f - r;
  if (x < 0.0f) r = 3.14159274f - r;
  return r;
}

// log2 for x >= 1 with |error| < 5e-3: exponent bits plus a quadratic in the mantissa. Feeds
// only the dither fraction of continuous mode, where that error is invisible.
float FastLog2(float x) {
  std::uint32_t bits;
  std::memcpy(&bits, &x, 4);
  const float exponent = static_cast<float>(static_cast<int>((bits >> 23) & 0xff) - 127);
  bits = (bits & 0x007fffffu) | 0x3f800000u;  // mantissa in [1, 2)
  float m;
  std::memcpy(&m, &bits, 4);
  return exponent + (-0.34484843f * m + 2.02466578f) * m - 1.67487759f;
}

}  // namespace

const char* VoxelDistanceToString(VoxelDistance d) {
  return d == VoxelDistance::kFoveaCentroid ? "fovea" : "region";
}

StatusOr<VoxelDistance> VoxelDistanceFromString(const std::string& s) {
  if (s == "fovea") return VoxelDistance::kFoveaCentroid;
  if (s == "region") return VoxelDistance::kPerRegionCentroid;
  return InvalidArgumentError("voxel distance must be 'fovea' or 'region', got '" + s + "'");
}

Status FoveationOptions::Validate() const {
  FR_RETURN_IF_ERROR(acuity.Validate());
  FR_RETURN_IF_ERROR(partition.Validate());
  if (!(fallback_distance_m > 0.0)) {
    return InvalidArgumentError("fallback_distance_m must be > 0, got " +
                                std::to_string(fallback_distance_m));
  }
  if (continuous_max_level < 1 || continuous_max_level > 20) {
    return InvalidArgumentError("continuous_max_level must be in 1..20, got " +
                                std::to_string(continuous_max_level));
  }
  return Status::Ok();
}

std::size_t FoveatedFrame::points_in() const {
  std::size_t n = 0;
  for (const auto& r : regions) n += r.points_in;
  return n;
}

std::size_t FoveatedFrame::points_out() const {
  std::size_t n = 0;
  for (const auto& r : regions) n += r.cloud.size();
  return n;
}

struct FoveatedSampler::Scratch {
  std::vector<std::uint8_t> labels;  // region (banded) or group (continuous) per point
  std::vector<std::size_t> counts;
  std::vector<std::uint32_t> order;       // point indices grouped by label
  std::vector<std::size_t> offsets;       // group g: order[offsets[g], offsets[g+1])
  std::vector<Eigen::Vector3d> centroid;  // per group, mean position (valid when non-empty)
  std::vector<Eigen::Vector3f> bbox_min, bbox_max;
  std::array<internal::VoxelAccumulator, 8> accumulators;
  // Per worker and group: counts, position sums and boxes of GroupByLabel's first pass.
  struct WorkerGroups {
    std::vector<std::size_t> count, cursor;
    std::vector<Eigen::Vector3d> sum;
    std::vector<Eigen::Vector3f> lo, hi;
  };
  std::array<WorkerGroups, 8> worker_groups;
};

FoveatedSampler::FoveatedSampler(const FoveationOptions& options, ParallelExecutor* executor)
    : options_(options),
      executor_(executor),
      partitioner_(executor),
      scratch_(std::make_unique<Scratch>()) {}

FoveatedSampler::~FoveatedSampler() = default;

double FoveatedSampler::BandVoxelSizeM(const Condition& condition, int region, double d0_m) const {
  double lo, hi;
  condition.RegionRangeDeg(region, &lo, &hi);
  const double e = RepresentativeEccentricityDeg(lo, hi, options_.eccentricity_sample);
  return ChainedVoxelSizeM(options_.acuity, BaseVoxelSizeM(options_.acuity, d0_m), e);
}

void FoveatedSampler::GroupByLabel(const PointCloud& cloud, int groups) {
  Scratch& s = *scratch_;
  const std::size_t n = cloud.size();
  const std::size_t workers =
      (executor_ != nullptr && n >= kParallelMinPoints)
          ? std::min<std::size_t>(executor_->workers(), s.worker_groups.size())
          : 1;
  auto run = [&](auto&& fn) {
    if (workers == 1) {
      fn(0, 0, n);
    } else {
      executor_->Run(n, fn);
    }
  };
  const float inf = std::numeric_limits<float>::max();
  // Pass 1: per worker, count, sum and bound each group.
  run([&](std::size_t w, std::size_t b, std::size_t e) {
    auto& g = s.worker_groups[w];
    g.count.assign(groups, 0);
    g.sum.assign(groups, Eigen::Vector3d::Zero());
    g.lo.assign(groups, Eigen::Vector3f::Constant(inf));
    g.hi.assign(groups, Eigen::Vector3f::Constant(-inf));
    for (std::size_t i = b; i < e; ++i) {
      const std::uint8_t l = s.labels[i];
      if (l >= groups) continue;  // culled
      const Eigen::Vector3f& p = cloud.positions[i];
      ++g.count[l];
      g.sum[l] += p.cast<double>();
      g.lo[l] = g.lo[l].cwiseMin(p);
      g.hi[l] = g.hi[l].cwiseMax(p);
    }
  });
  // Offsets: group by group, worker 0's points first, so the order is the serial one.
  s.offsets.assign(groups + 1, 0);
  s.centroid.assign(groups, Eigen::Vector3d::Zero());
  s.bbox_min.assign(groups, Eigen::Vector3f::Constant(inf));
  s.bbox_max.assign(groups, Eigen::Vector3f::Constant(-inf));
  std::size_t cursor = 0;
  for (int l = 0; l < groups; ++l) {
    s.offsets[l] = cursor;
    for (std::size_t w = 0; w < workers; ++w) {
      auto& g = s.worker_groups[w];
      g.cursor.resize(groups);
      g.cursor[l] = cursor;
      cursor += g.count[l];
      s.centroid[l] += g.sum[l];
      s.bbox_min[l] = s.bbox_min[l].cwiseMin(g.lo[l]);
      s.bbox_max[l] = s.bbox_max[l].cwiseMax(g.hi[l]);
    }
    const std::size_t count = cursor - s.offsets[l];
    if (count > 0) s.centroid[l] /= static_cast<double>(count);
  }
  s.offsets[groups] = cursor;
  s.order.resize(cursor);
  // Pass 2: scatter indices.
  run([&](std::size_t w, std::size_t b, std::size_t e) {
    auto& g = s.worker_groups[w];
    for (std::size_t i = b; i < e; ++i) {
      const std::uint8_t l = s.labels[i];
      if (l >= groups) continue;
      s.order[g.cursor[l]++] = static_cast<std::uint32_t>(i);
    }
  });
}

namespace {

// The fallback of the fovea-centroid rule: with no point in the fovea cone, the point closest
// in angle to the gaze ray stands for the gaze target G. Updates (best_cos, best_dist) with
// `cloud`'s points, so that several clouds give the answer of their union.
void ClosestInAngle(const PointCloud& cloud, const Gaze& gaze, double* best_cos,
                    double* best_dist) {
  for (const auto& p : cloud.positions) {
    const Eigen::Vector3f v = p - gaze.origin_m;
    const float len = v.norm();
    if (len <= 0.0f) continue;
    const double c = v.dot(gaze.direction) / len;
    if (c > *best_cos) *best_cos = c, *best_dist = len;
  }
}

}  // namespace

double FoveatedSampler::FoveaDistance(const PointCloud& cloud, const Gaze& gaze,
                                      bool* is_fallback) const {
  const Scratch& s = *scratch_;
  *is_fallback = s.offsets[1] == s.offsets[0];
  if (!*is_fallback) return (s.centroid[0] - gaze.origin_m.cast<double>()).norm();
  double best_cos = -2.0, best_dist = options_.fallback_distance_m;
  ClosestInAngle(cloud, gaze, &best_cos, &best_dist);
  return best_dist;
}

void FoveatedSampler::VoxelizeGroup(const PointCloud& cloud, int group, double voxel_m,
                                    const Eigen::Vector3f* origin, PointCloud* out) {
  Scratch& s = *scratch_;
  out->clear();
  const std::size_t begin = s.offsets[group], end = s.offsets[group + 1];
  if (begin == end) return;
  const Eigen::Vector3f lo = origin != nullptr ? *origin : s.bbox_min[group];
  // Keep the group inside the accumulator's key range (only matters for absurdly fine voxels).
  const double extent = (s.bbox_max[group] - lo).maxCoeff();
  voxel_m = std::max(voxel_m, extent / kMaxVoxelsPerAxis);
  const bool normals = cloud.has_normals(), radii = cloud.has_radii();
  const std::size_t n = end - begin;
  const std::size_t workers =
      (executor_ != nullptr && n >= kParallelMinPoints)
          ? std::min<std::size_t>(executor_->workers(), s.accumulators.size())
          : 1;
  auto& acc = s.accumulators;
  if (workers == 1) {
    acc[0].Reset(voxel_m, lo, n, normals, radii);
    for (std::size_t k = begin; k < end; ++k) acc[0].Add(cloud, s.order[k]);
  } else {
    executor_->Run(n, [&](std::size_t w, std::size_t b, std::size_t e) {
      acc[w].Reset(voxel_m, lo, e - b, normals, radii);
      for (std::size_t k = b; k < e; ++k) acc[w].Add(cloud, s.order[begin + k]);
    });
    for (std::size_t w = 1; w < workers; ++w) acc[0].Merge(acc[w]);
  }
  acc[0].Emit(out);
}

void FoveatedSampler::Run(const PointCloud& cloud, const Gaze& gaze, const Condition& condition,
                          FoveatedFrame* out, QualityPlanner* planner) {
  out->partition_ms = out->sampling_ms = 0.0;
  out->d0_is_fallback = false;
  out->quality = 1.0;
  out->stage = QualityStage::kBase;
  if (condition.kind == ConditionKind::kReference) {
    out->regions.resize(1);
    RegionCloud& r = out->regions[0];
    r.index = 0;
    r.eccentricity_lo_deg = 0.0;
    r.eccentricity_hi_deg = 180.0;
    r.voxel_size_m = 0.0;
    r.points_in = cloud.size();
    r.cloud = cloud;
    out->d0_m = out->v0_m = 0.0;
    return;
  }
  if (condition.kind == ConditionKind::kContinuous) {
    RunContinuous(cloud, gaze, condition, out);
  } else {
    RunBanded(cloud, gaze, condition, out, nullptr, planner);
  }
}

void FoveatedSampler::RunObject(const PointCloud& cloud, const Gaze& gaze,
                                const Condition& condition, const ObjectOverrides& overrides,
                                FoveatedFrame* out) {
  if (condition.kind != ConditionKind::kBanded) {
    Run(cloud, gaze, condition, out);
    return;
  }
  out->partition_ms = out->sampling_ms = 0.0;
  out->d0_is_fallback = false;
  out->quality = 1.0;
  out->stage = QualityStage::kBase;
  RunBanded(cloud, gaze, condition, out, &overrides);
}

double FoveatedSampler::FoveaDistanceM(const PointCloud& cloud, const Gaze& gaze) {
  static const std::vector<double> kFoveaOnly = {kFoveaBoundDeg};
  partitioner_.Partition(cloud, gaze, kFoveaOnly, options_.partition, &scratch_->labels);
  GroupByLabel(cloud, 2);
  bool fallback = false;
  return FoveaDistance(cloud, gaze, &fallback);
}

double FoveatedSampler::FoveaDistanceM(const std::vector<const PointCloud*>& clouds,
                                       const Gaze& gaze) {
  static const std::vector<double> kFoveaOnly = {kFoveaBoundDeg};
  // The fovea centroid of the union: the sum and count of every cloud's fovea points.
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  std::size_t count = 0;
  for (const PointCloud* cloud : clouds) {
    if (cloud->empty()) continue;
    partitioner_.Partition(*cloud, gaze, kFoveaOnly, options_.partition, &scratch_->labels);
    const auto& labels = scratch_->labels;
    for (std::size_t i = 0; i < cloud->size(); ++i) {
      if (labels[i] != 0) continue;
      sum += cloud->positions[i].cast<double>();
      ++count;
    }
  }
  if (count > 0) {
    return (sum / static_cast<double>(count) - gaze.origin_m.cast<double>()).norm();
  }
  double best_cos = -2.0, best_dist = options_.fallback_distance_m;
  for (const PointCloud* cloud : clouds) ClosestInAngle(*cloud, gaze, &best_cos, &best_dist);
  return best_dist;
}

void FoveatedSampler::RunBanded(const PointCloud& cloud, const Gaze& gaze, const Condition& c,
                                FoveatedFrame* out, const ObjectOverrides* overrides,
                                QualityPlanner* planner) {
  Scratch& s = *scratch_;
  StageTimer timer;
  const bool uniform = c.kind == ConditionKind::kUniform;
  // F0 has no partition, but d0 is still taken from the fovea cone (5°, Table 3.1).
  static const std::vector<double> kFoveaOnly = {kFoveaBoundDeg};
  const std::vector<double> bounds =
      uniform ? kFoveaOnly : WidenedBoundsDeg(c.bounds_deg, gaze.uncertainty_deg);
  partitioner_.Partition(cloud, gaze, bounds, options_.partition, &s.labels);
  const int regions = static_cast<int>(bounds.size()) + 1;
  if (overrides != nullptr && !overrides->allow_fovea && regions > 1) {
    for (auto& l : s.labels) l = l == 0 ? 1 : l;
  }
  GroupByLabel(cloud, regions);
  out->partition_ms = timer.ElapsedMs();
  timer.Restart();

  if (overrides != nullptr && overrides->d0_m > 0.0) {
    out->d0_m = overrides->d0_m;
  } else {
    out->d0_m = FoveaDistance(cloud, gaze, &out->d0_is_fallback);
  }
  out->v0_m = BaseVoxelSizeM(options_.acuity, out->d0_m);
  if (uniform) {
    // One region: every kept point, sampled with the far-peripheral voxel.
    out->regions.resize(1);
    RegionCloud& rc = out->regions[0];
    rc.index = 0;
    rc.eccentricity_lo_deg = 0.0;
    rc.eccentricity_hi_deg = 180.0;
    rc.points_in = s.offsets[2];
    rc.voxel_size_m = BandVoxelSizeM(c, 0, out->d0_m);
    // Merge the two groups' boxes into group 1 so VoxelizeGroup covers [offsets[0], offsets[2]).
    s.bbox_min[1] = s.bbox_min[1].cwiseMin(s.bbox_min[0]);
    s.bbox_max[1] = s.bbox_max[1].cwiseMax(s.bbox_max[0]);
    s.offsets[1] = s.offsets[0];
    VoxelizeGroup(cloud, 1, rc.voxel_size_m, nullptr, &rc.cloud);
    out->sampling_ms = timer.ElapsedMs();
    return;
  }
  out->regions.resize(regions);
  // The base condition's voxels (0 = the untouched fovea).
  for (int r = 0; r < regions; ++r) {
    RegionCloud& rc = out->regions[r];
    rc.index = r;
    rc.points_in = s.offsets[r + 1] - s.offsets[r];
    rc.keep_fraction = 1.0;
    // The geometric range of the region (the rest region reaches behind the eye).
    rc.eccentricity_lo_deg = r == 0 ? 0.0 : bounds[r - 1];
    rc.eccentricity_hi_deg = r == regions - 1 ? 180.0 : bounds[r];
    double d = out->d0_m;
    if (options_.voxel_distance == VoxelDistance::kPerRegionCentroid && rc.points_in > 0) {
      d = (s.centroid[r] - gaze.origin_m.cast<double>()).norm();
    }
    rc.voxel_size_m = r == 0 ? 0.0 : BandVoxelSizeM(c, r, d);
  }
  if (c.adaptive && regions >= 2) ApplyQualityLadder(planner, out);
  for (int r = 0; r < regions; ++r) {
    RegionCloud& rc = out->regions[r];
    if (rc.voxel_size_m <= 0.0) {  // the fovea is untouched unless the ladder reached it
      CopyPoints(cloud, s.order, s.offsets[r], s.offsets[r + 1], &rc.cloud);
    } else {
      VoxelizeGroup(cloud, r, rc.voxel_size_m, nullptr, &rc.cloud);
    }
    if (rc.keep_fraction < 1.0) KeepVoxelFraction(rc.voxel_size_m, rc.keep_fraction, &rc.cloud);
  }
  out->sampling_ms = timer.ElapsedMs();
}

void FoveatedSampler::ApplyQualityLadder(QualityPlanner* planner, FoveatedFrame* out) const {
  const int regions = static_cast<int>(out->regions.size());
  // The fovea may coarsen, at the very bottom, up to the rest region's (far-peripheral) voxel.
  const double v_far = out->regions.back().voxel_size_m;
  const double fovea_max = v_far > out->v0_m ? std::log2(v_far / out->v0_m) : 1.0;
  const QualityLadder ladder(regions, fovea_max, options_.ladder);
  std::vector<RegionPlan> plans(regions);
  for (int r = 0; r < regions; ++r) {
    plans[r].region = r;
    plans[r].points_in = out->regions[r].points_in;
    plans[r].base_voxel_m = r == 0 ? out->v0_m : out->regions[r].voxel_size_m;
    plans[r].distance_m = out->d0_m;
  }
  const double q =
      planner != nullptr ? std::clamp(planner->ChooseQuality(plans, ladder), 0.0, 1.0) : 1.0;
  for (int r = 0; r < regions; ++r) {
    const RegionAdjustment a = ladder.Adjust(r, q);
    RegionCloud& rc = out->regions[r];
    if (r == 0) {
      rc.voxel_size_m = a.voxel_scale > 1.0 ? out->v0_m * a.voxel_scale : 0.0;
    } else {
      rc.voxel_size_m *= a.voxel_scale;
    }
    rc.keep_fraction = a.keep_fraction;
  }
  out->quality = q;
  out->stage = ladder.Stage(q);
}

void FoveatedSampler::KeepVoxelFraction(double voxel_m, double keep, PointCloud* cloud) {
  // World-aligned cells: the same cells survive from frame to frame (no flicker).
  const double inv = 1.0 / std::max(voxel_m, 1e-6);
  std::size_t kept = 0;
  for (std::size_t i = 0; i < cloud->size(); ++i) {
    const Eigen::Vector3f& p = cloud->positions[i];
    const double h = VoxelKeepHash(static_cast<std::int64_t>(std::floor(p.x() * inv)),
                                   static_cast<std::int64_t>(std::floor(p.y() * inv)),
                                   static_cast<std::int64_t>(std::floor(p.z() * inv)));
    if (h >= keep) continue;
    if (kept != i) {
      cloud->positions[kept] = cloud->positions[i];
      cloud->colours_rgb[kept] = cloud->colours_rgb[i];
      if (cloud->has_normals()) cloud->normals[kept] = cloud->normals[i];
      if (cloud->has_radii()) cloud->radii_m[kept] = cloud->radii_m[i];
    }
    ++kept;
  }
  cloud->positions.resize(kept);
  cloud->colours_rgb.resize(kept);
  if (cloud->has_normals()) cloud->normals.resize(kept);
  if (cloud->has_radii()) cloud->radii_m.resize(kept);
}

void FoveatedSampler::RunContinuous(const PointCloud& cloud, const Gaze& gaze, const Condition& c,
                                    FoveatedFrame* out) {
  Scratch& s = *scratch_;
  StageTimer timer;
  const std::vector<double> fovea = WidenedBoundsDeg({c.bounds_deg.front()}, gaze.uncertainty_deg);
  partitioner_.Partition(cloud, gaze, fovea, options_.partition, &s.labels);
  GroupByLabel(cloud, 2);
  out->partition_ms = timer.ElapsedMs();
  timer.Restart();
  out->d0_m = FoveaDistance(cloud, gaze, &out->d0_is_fallback);
  out->v0_m = BaseVoxelSizeM(options_.acuity, out->d0_m);
  const float inv_v_base = static_cast<float>(1.0 / out->v0_m);
  const int max_level = options_.continuous_max_level;
  const SmallAngleSpacing acuity(options_.acuity);
  // A grid origin common to all levels keeps a coarse voxel (on which the dither decides)
  // exactly the union of eight fine ones.
  const Eigen::Vector3f lo = s.bbox_min[1];
  std::array<float, 24> inv_coarse{};
  for (int l = 0; l < max_level + 1 && l < 23; ++l) {
    inv_coarse[l] = static_cast<float>(1.0 / (out->v0_m * std::ldexp(1.0, l + 1)));
  }
  // Relabel every peripheral point with its dithered level + 1 (the fovea stays 0).
  auto level_kernel = [&](std::size_t, std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      if (s.labels[i] != 1) continue;
      const Eigen::Vector3f v = cloud.positions[i] - gaze.origin_m;
      const float along = v.dot(gaze.direction);
      const float dist2 = v.squaredNorm();
      const float perp = std::sqrt(std::max(0.0f, dist2 - along * along));
      // E up to π behind the eye.
      const float spacing = acuity.SpacingM(std::sqrt(dist2), FastAtan2NonNegY(perp, along));
      const float f = std::clamp(FastLog2(std::max(spacing * inv_v_base, 1.0f)), 0.0f,
                                 static_cast<float>(max_level));
      int level = static_cast<int>(f);
      const float frac = f - static_cast<float>(level);
      if (level < max_level && frac > 0.0f) {
        // One decision per coarse voxel, so a coarse voxel is either all coarse or all fine.
        const Eigen::Vector3f q = (cloud.positions[i] - lo) * inv_coarse[level];
        const std::uint64_t h =
            HashCell(static_cast<std::int64_t>(q.x()), static_cast<std::int64_t>(q.y()),
                     static_cast<std::int64_t>(q.z()), level + 1);
        const float u = static_cast<float>(h >> 40) * (1.0f / 16777216.0f);
        if (u < frac) ++level;
      }
      s.labels[i] = static_cast<std::uint8_t>(level + 1);
    }
  };
  if (executor_ != nullptr && cloud.size() >= kParallelMinPoints) {
    executor_->Run(cloud.size(), level_kernel);
  } else {
    level_kernel(0, 0, cloud.size());
  }
  const int groups = max_level + 2;
  GroupByLabel(cloud, groups);
  out->regions.clear();
  for (int g = 0; g < groups; ++g) {
    const std::size_t begin = s.offsets[g], end = s.offsets[g + 1];
    if (g > 0 && begin == end) continue;
    out->regions.emplace_back();
    RegionCloud& rc = out->regions.back();
    rc.index = static_cast<int>(out->regions.size()) - 1;
    rc.points_in = end - begin;
    rc.eccentricity_lo_deg = g == 0 ? 0.0 : fovea[0];
    rc.eccentricity_hi_deg = g == 0 ? fovea[0] : 180.0;
    if (g == 0) {
      rc.voxel_size_m = 0.0;
      CopyPoints(cloud, s.order, begin, end, &rc.cloud);
    } else {
      rc.voxel_size_m = out->v0_m * std::ldexp(1.0, g - 1);
      VoxelizeGroup(cloud, g, rc.voxel_size_m, &lo, &rc.cloud);
    }
  }
  out->sampling_ms = timer.ElapsedMs();
}

}  // namespace fr::foveation
