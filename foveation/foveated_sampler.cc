#include "foveation/foveated_sampler.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "core/clock.h"
#include "foveation/internal/voxel_accumulator.h"

namespace fr::foveation {
namespace {

constexpr double kDegToRad = M_PI / 180.0;
constexpr double kMaxVoxelsPerAxis = 2'000'000.0;  // below the accumulator's 2^21 key range
constexpr std::size_t kParallelMinPoints = 20'000;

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
  std::vector<std::uint8_t> labels;
  std::vector<std::size_t> counts;
  std::vector<std::uint32_t> order;     // point indices grouped by region
  std::vector<std::size_t> offsets;     // region r: order[offsets[r], offsets[r+1])
  std::vector<Eigen::Vector3f> bbox_min;
  std::vector<Eigen::Vector3d> centroid;
  std::vector<float> spacing;           // continuous mode: per point
  std::array<internal::VoxelAccumulator, 8> accumulators;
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

double FoveatedSampler::FoveaDistance(const PointCloud& cloud, const Gaze& gaze,
                                      const std::vector<std::uint8_t>& labels,
                                      bool* is_fallback) const {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  std::size_t n = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (labels[i] == 0) {
      sum += cloud.positions[i].cast<double>();
      ++n;
    }
  }
  *is_fallback = n == 0;
  if (n > 0) return (sum / static_cast<double>(n) - gaze.origin_m.cast<double>()).norm();
  // Fallback: the point closest in angle to the gaze ray stands for the gaze target G.
  double best_cos = -2.0, best_dist = options_.fallback_distance_m;
  for (const auto& p : cloud.positions) {
    const Eigen::Vector3f v = p - gaze.origin_m;
    const float len = v.norm();
    if (len <= 0.0f) continue;
    const double c = v.dot(gaze.direction) / len;
    if (c > best_cos) best_cos = c, best_dist = len;
  }
  return best_dist;
}

void FoveatedSampler::VoxelizeIndices(const PointCloud& cloud,
                                      const std::vector<std::uint32_t>& indices, std::size_t begin,
                                      std::size_t end, double voxel_m,
                                      const Eigen::Vector3f* origin, PointCloud* out) {
  out->clear();
  if (begin == end) return;
  Eigen::Vector3f lo = cloud.positions[indices[begin]], hi = lo;
  for (std::size_t k = begin; k < end; ++k) {
    lo = lo.cwiseMin(cloud.positions[indices[k]]);
    hi = hi.cwiseMax(cloud.positions[indices[k]]);
  }
  if (origin != nullptr) lo = *origin;
  // Keep the region inside the accumulator's key range (only matters for absurdly fine voxels).
  const double extent = (hi - lo).maxCoeff();
  voxel_m = std::max(voxel_m, extent / kMaxVoxelsPerAxis);
  const bool normals = cloud.has_normals(), radii = cloud.has_radii();
  const std::size_t n = end - begin;
  const std::size_t workers =
      (executor_ != nullptr && n >= kParallelMinPoints)
          ? std::min<std::size_t>(executor_->workers(), scratch_->accumulators.size())
          : 1;
  auto& acc = scratch_->accumulators;
  if (workers == 1) {
    acc[0].Reset(voxel_m, lo, n, normals, radii);
    for (std::size_t k = begin; k < end; ++k) acc[0].Add(cloud, indices[k]);
  } else {
    executor_->Run(n, [&](std::size_t w, std::size_t b, std::size_t e) {
      acc[w].Reset(voxel_m, lo, e - b, normals, radii);
      for (std::size_t k = b; k < e; ++k) acc[w].Add(cloud, indices[begin + k]);
    });
    for (std::size_t w = 1; w < workers; ++w) acc[0].Merge(acc[w]);
  }
  acc[0].Emit(out);
}

void FoveatedSampler::Run(const PointCloud& cloud, const Gaze& gaze, const Condition& condition,
                          FoveatedFrame* out) {
  out->partition_ms = out->sampling_ms = 0.0;
  out->d0_is_fallback = false;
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
    RunBanded(cloud, gaze, condition, out);
  }
}

void FoveatedSampler::RunBanded(const PointCloud& cloud, const Gaze& gaze, const Condition& c,
                                FoveatedFrame* out) {
  Scratch& s = *scratch_;
  StageTimer timer;
  const bool uniform = c.kind == ConditionKind::kUniform;
  // F0 has no partition, but d0 is still taken from the fovea cone (5°, Table 3.1).
  static const std::vector<double> kFoveaOnly = {5.0};
  const std::vector<double>& bounds = uniform ? kFoveaOnly : c.bounds_deg;
  partitioner_.Partition(cloud, gaze, bounds, options_.partition, &s.labels, &s.counts);
  const int regions = uniform ? 1 : static_cast<int>(bounds.size()) + 1;

  // Group indices by region (counting sort) and accumulate region centroids.
  s.offsets.assign(regions + 1, 0);
  if (uniform) {
    std::size_t kept = 0;
    for (auto l : s.labels) kept += l != kCulled;
    s.offsets[1] = kept;
  } else {
    for (int r = 0; r < regions; ++r) s.offsets[r + 1] = s.offsets[r] + s.counts[r];
  }
  s.order.resize(s.offsets[regions]);
  s.centroid.assign(regions, Eigen::Vector3d::Zero());
  {
    std::vector<std::size_t>& cursor = s.counts;  // reused as write cursors
    cursor.assign(s.offsets.begin(), s.offsets.end() - 1);
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const std::uint8_t l = s.labels[i];
      if (l == kCulled) continue;
      const int r = uniform ? 0 : l;
      s.order[cursor[r]++] = static_cast<std::uint32_t>(i);
      s.centroid[r] += cloud.positions[i].cast<double>();
    }
  }
  out->partition_ms = timer.ElapsedMs();
  timer.Restart();

  out->d0_m = FoveaDistance(cloud, gaze, s.labels, &out->d0_is_fallback);
  out->v0_m = BaseVoxelSizeM(options_.acuity, out->d0_m);
  out->regions.resize(regions);
  for (int r = 0; r < regions; ++r) {
    RegionCloud& rc = out->regions[r];
    rc.index = r;
    const std::size_t begin = s.offsets[r], end = s.offsets[r + 1];
    rc.points_in = end - begin;
    // The geometric range of the region (the rest region reaches behind the eye).
    rc.eccentricity_lo_deg = (uniform || r == 0) ? 0.0 : bounds[r - 1];
    rc.eccentricity_hi_deg = (uniform || r == regions - 1) ? 180.0 : bounds[r];
    if (!uniform && r == 0) {  // the fovea is never touched
      rc.voxel_size_m = 0.0;
      CopyPoints(cloud, s.order, begin, end, &rc.cloud);
      continue;
    }
    double d = out->d0_m;
    if (options_.voxel_distance == VoxelDistance::kPerRegionCentroid && rc.points_in > 0) {
      d = (s.centroid[r] / static_cast<double>(rc.points_in) - gaze.origin_m.cast<double>()).norm();
    }
    // F0: one region sampled with the far-peripheral voxel (Condition::RegionRangeDeg).
    rc.voxel_size_m = BandVoxelSizeM(c, uniform ? 0 : r, d);
    VoxelizeIndices(cloud, s.order, begin, end, rc.voxel_size_m, nullptr, &rc.cloud);
  }
  out->sampling_ms = timer.ElapsedMs();
}

void FoveatedSampler::RunContinuous(const PointCloud& cloud, const Gaze& gaze, const Condition& c,
                                    FoveatedFrame* out) {
  Scratch& s = *scratch_;
  StageTimer timer;
  const std::vector<double> fovea = {c.bounds_deg.front()};
  partitioner_.Partition(cloud, gaze, fovea, options_.partition, &s.labels, &s.counts);
  out->partition_ms = timer.ElapsedMs();
  timer.Restart();
  out->d0_m = FoveaDistance(cloud, gaze, s.labels, &out->d0_is_fallback);
  out->v0_m = BaseVoxelSizeM(options_.acuity, out->d0_m);
  const double v_base = out->v0_m;
  const int max_level = options_.continuous_max_level;
  const AcuityModel& acuity = options_.acuity;

  // Per point: the dithered level (fovea = -1, culled = -2), stored in `spacing` as a float.
  const std::size_t n = cloud.size();
  s.spacing.resize(n);
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::max());
  for (std::size_t i = 0; i < n; ++i) {
    if (s.labels[i] != 1) continue;
    lo = lo.cwiseMin(cloud.positions[i]);
  }
  auto level_kernel = [&](std::size_t, std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      const std::uint8_t l = s.labels[i];
      if (l != 1) {
        s.spacing[i] = l == 0 ? -1.0f : -2.0f;
        continue;
      }
      const Eigen::Vector3f v = cloud.positions[i] - gaze.origin_m;
      const double along = v.dot(gaze.direction);
      const double perp = std::sqrt(std::max(0.0, static_cast<double>(v.squaredNorm()) - along * along));
      const double ecc_deg = std::atan2(perp, along) / kDegToRad;  // up to 180 behind the eye
      const double spacing = v.norm() * std::tan(std::min(acuity.MarDeg(ecc_deg), 60.0) * kDegToRad);
      const double f = std::clamp(std::log2(std::max(spacing, 1e-9) / v_base), 0.0,
                                  static_cast<double>(max_level));
      int level = static_cast<int>(std::floor(f));
      const double frac = f - level;
      if (level < max_level && frac > 0.0) {
        // One decision per coarse voxel, so a coarse voxel is either all coarse or all fine.
        const double coarse = v_base * std::ldexp(1.0, level + 1);
        const Eigen::Vector3f q = (cloud.positions[i] - lo) / static_cast<float>(coarse);
        const std::uint64_t h =
            HashCell(static_cast<std::int64_t>(std::floor(q.x())),
                     static_cast<std::int64_t>(std::floor(q.y())),
                     static_cast<std::int64_t>(std::floor(q.z())), level + 1);
        const double u = (h >> 11) * (1.0 / 9007199254740992.0);
        if (u < frac) ++level;
      }
      s.spacing[i] = static_cast<float>(level);
    }
  };
  if (executor_ != nullptr) {
    executor_->Run(n, level_kernel);
  } else {
    level_kernel(0, 0, n);
  }
  // Group: fovea first, then levels 0..max_level.
  const int groups = max_level + 2;
  s.offsets.assign(groups + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const float l = s.spacing[i];
    if (l < -1.5f) continue;
    ++s.offsets[static_cast<int>(l) + 2];
  }
  for (int g = 0; g < groups; ++g) s.offsets[g + 1] += s.offsets[g];
  s.order.resize(s.offsets[groups]);
  s.counts.assign(s.offsets.begin(), s.offsets.end() - 1);
  for (std::size_t i = 0; i < n; ++i) {
    const float l = s.spacing[i];
    if (l < -1.5f) continue;
    s.order[s.counts[static_cast<int>(l) + 1]++] = static_cast<std::uint32_t>(i);
  }
  out->regions.clear();
  out->regions.reserve(groups);
  for (int g = 0; g < groups; ++g) {
    const std::size_t begin = s.offsets[g], end = s.offsets[g + 1];
    if (g > 0 && begin == end) continue;
    RegionCloud rc;
    rc.index = static_cast<int>(out->regions.size());
    rc.points_in = end - begin;
    if (g == 0) {
      rc.eccentricity_lo_deg = 0.0;
      rc.eccentricity_hi_deg = fovea[0];
      rc.voxel_size_m = 0.0;
      CopyPoints(cloud, s.order, begin, end, &rc.cloud);
    } else {
      const int level = g - 1;
      rc.voxel_size_m = v_base * std::ldexp(1.0, level);
      rc.eccentricity_lo_deg = fovea[0];
      rc.eccentricity_hi_deg = 180.0;
      // The grid origin common to all levels keeps a coarse voxel (on which the dither decided)
      // exactly the union of eight fine ones.
      VoxelizeIndices(cloud, s.order, begin, end, rc.voxel_size_m, &lo, &rc.cloud);
    }
    out->regions.push_back(std::move(rc));
  }
  out->sampling_ms = timer.ElapsedMs();
}

}  // namespace fr::foveation
