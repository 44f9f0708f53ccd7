#include "foveation/gaze_cone_partitioner.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "core/units.h"
#include "core/validate.h"
#include "foveation/internal/parallel_min_points.h"

namespace fr::foveation {

double EccentricityDeg(const Gaze& gaze, const Eigen::Vector3f& p) {
  const Eigen::Vector3d v = (p - gaze.origin_m).cast<double>();
  const double n = v.norm();
  if (n == 0.0) return 180.0;
  const double c = std::clamp(v.dot(gaze.direction.cast<double>()) / n, -1.0, 1.0);
  return RadToDeg(std::acos(c));
}

void GazeConePartitioner::Partition(const PointCloud& cloud, const Gaze& gaze,
                                    const std::vector<double>& bounds_deg,
                                    const PartitionOptions& options,
                                    std::vector<std::uint8_t>* labels,
                                    std::vector<std::size_t>* counts) const {
  const std::size_t n = cloud.size();
  const int bounds = static_cast<int>(bounds_deg.size());
  labels->resize(n);
  // tan² of each bound, in double then stored as float: the comparison below runs in float,
  // whose 24-bit mantissa resolves angles to ~1e-5 degrees at these magnitudes.
  std::array<float, 33> tan2{};
  for (int i = 0; i < bounds; ++i) {
    const double t = std::tan(DegToRad(bounds_deg[i]));
    tan2[i] = static_cast<float>(t * t);
  }
  const std::uint8_t rest = static_cast<std::uint8_t>(bounds);
  const std::uint8_t behind = options.behind_eye == OutsidePolicy::kCull ? kCulled : rest;
  const std::uint8_t beyond = options.cull_beyond_last_bound ? kCulled : rest;
  const Eigen::Vector3f h = gaze.origin_m, l = gaze.direction;
  const Eigen::Vector3f* points = cloud.positions.data();
  std::uint8_t* out = labels->data();
  std::array<std::array<std::size_t, 34>, 8> partial_counts{};

  auto kernel = [&](std::size_t worker, std::size_t begin, std::size_t end) {
    auto& local = partial_counts[worker];
    for (std::size_t i = begin; i < end; ++i) {
      const Eigen::Vector3f v = points[i] - h;
      const float along = v.dot(l);
      std::uint8_t label;
      if (!(along > 0.0f)) {
        label = behind;
      } else {
        const float perp2 = std::max(0.0f, v.squaredNorm() - along * along);
        const float along2 = along * along;
        label = beyond;
        for (int r = 0; r < bounds; ++r) {
          if (perp2 <= tan2[r] * along2) {
            label = static_cast<std::uint8_t>(r);
            break;
          }
        }
      }
      out[i] = label;
      ++local[label == kCulled ? 33 : label];
    }
  };
  if (executor_ != nullptr && n >= kParallelMinPoints &&
      executor_->workers() <= partial_counts.size()) {
    executor_->Run(n, kernel);
  } else {
    kernel(0, 0, n);
  }
  if (counts != nullptr) {
    counts->assign(bounds + 1, 0);
    for (const auto& local : partial_counts) {
      for (int r = 0; r <= bounds; ++r) (*counts)[r] += local[r];
    }
  }
}

std::vector<double> WidenedBoundsDeg(const std::vector<double>& bounds_deg, double uncertainty_deg,
                                     int widened) {
  std::vector<double> out = bounds_deg;
  if (!(uncertainty_deg > 0.0)) return out;  // also NaN: no widening
  constexpr double kMaxBoundDeg = 89.0, kMinStepDeg = 0.5;
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (static_cast<int>(i) < widened) out[i] += uncertainty_deg;
    if (i > 0) out[i] = std::max(out[i], out[i - 1] + kMinStepDeg);
  }
  // Keep every bound inside (0, 89], still strictly increasing.
  for (std::size_t i = out.size(); i-- > 0;) {
    const double limit = kMaxBoundDeg - kMinStepDeg * static_cast<double>(out.size() - 1 - i);
    out[i] = std::min(out[i], limit);
  }
  return out;
}

Status PartitionOptions::Validate() const {
  if (behind_eye != OutsidePolicy::kRestRegion && behind_eye != OutsidePolicy::kCull) {
    return InvalidArgumentError("partition.behind_eye: unknown policy");
  }
  return Status::Ok();
}

}  // namespace fr::foveation
