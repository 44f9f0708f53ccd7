#include "remote_server/reconstruction/trajectory_metrics.h"

#include <algorithm>
#include <cmath>
#include <tuple>

#include <Eigen/Geometry>

#include "core/units.h"

namespace fr::recon {

StatusOr<TrajectoryError> CompareTrajectories(const std::vector<Eigen::Isometry3d>& estimate,
                                              const std::vector<Eigen::Isometry3d>& truth,
                                              int rpe_delta) {
  if (estimate.size() != truth.size()) {
    return InvalidArgumentError(
        "trajectories differ in length: " + std::to_string(estimate.size()) + " estimated vs " +
        std::to_string(truth.size()) + " true poses");
  }
  if (estimate.size() < 3)
    return InvalidArgumentError("need at least 3 poses to compare trajectories");
  if (rpe_delta < 1) return InvalidArgumentError("rpe_delta must be >= 1");
  const std::size_t n = estimate.size();
  Eigen::Matrix3Xd src(3, n), dst(3, n);
  for (std::size_t i = 0; i < n; ++i) {
    src.col(static_cast<Eigen::Index>(i)) = estimate[i].translation();
    dst.col(static_cast<Eigen::Index>(i)) = truth[i].translation();
  }
  TrajectoryError e;
  e.poses = n;
  e.alignment.matrix() = Eigen::umeyama(src, dst, /*with_scaling=*/false);
  std::vector<double> err(n);
  double sq = 0, sum = 0;
  for (std::size_t i = 0; i < n; ++i) {
    err[i] = (e.alignment * estimate[i].translation() - truth[i].translation()).norm();
    sq += err[i] * err[i];
    sum += err[i];
  }
  e.ate_rmse_m = std::sqrt(sq / n);
  e.ate_mean_m = sum / n;
  e.ate_max_m = *std::max_element(err.begin(), err.end());
  std::nth_element(err.begin(), err.begin() + n / 2, err.end());
  e.ate_median_m = err[n / 2];

  double t_sq = 0, r_sq = 0;
  std::size_t pairs = 0;
  for (std::size_t i = 0; i + rpe_delta < n; ++i) {
    const Eigen::Isometry3d dq = truth[i].inverse() * truth[i + rpe_delta];
    const Eigen::Isometry3d dp = estimate[i].inverse() * estimate[i + rpe_delta];
    const Eigen::Isometry3d d = dq.inverse() * dp;
    t_sq += d.translation().squaredNorm();
    const double angle = RadToDeg(Eigen::AngleAxisd(d.linear()).angle());
    r_sq += angle * angle;
    ++pairs;
  }
  if (pairs > 0) {
    e.rpe_translation_rmse_m = std::sqrt(t_sq / pairs);
    e.rpe_rotation_rmse_deg = std::sqrt(r_sq / pairs);
  }
  return e;
}

AssociatedTrajectories AssociateByTime(const std::vector<dataset_io::StampedPose>& estimate,
                                       const std::vector<dataset_io::StampedPose>& reference,
                                       double max_gap_s) {
  // Candidate pairs: each estimate sample with its two neighbours in time in the reference
  // (sorted by time) — the nearest one is among them.
  std::vector<std::size_t> order(reference.size());
  for (std::size_t j = 0; j < order.size(); ++j) order[j] = j;
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return reference[a].t < reference[b].t; });
  std::vector<std::tuple<double, std::size_t, std::size_t>> candidates;  // gap, estimate, reference
  for (std::size_t i = 0; i < estimate.size(); ++i) {
    const double t = estimate[i].t;
    auto it = std::lower_bound(order.begin(), order.end(), t,
                               [&](std::size_t j, double time) { return reference[j].t < time; });
    for (auto c : {it, it == order.begin() ? order.end() : it - 1}) {
      if (c == order.end()) continue;
      const double gap = std::abs(reference[*c].t - t);
      if (gap <= max_gap_s) candidates.emplace_back(gap, i, *c);
    }
  }
  std::sort(candidates.begin(), candidates.end());
  std::vector<bool> estimate_used(estimate.size(), false), reference_used(reference.size(), false);
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  for (const auto& [gap, i, j] : candidates) {
    if (estimate_used[i] || reference_used[j]) continue;
    estimate_used[i] = reference_used[j] = true;
    pairs.emplace_back(i, j);
  }
  std::sort(pairs.begin(), pairs.end(), [&](const auto& a, const auto& b) {
    return estimate[a.first].t < estimate[b.first].t;
  });
  AssociatedTrajectories out;
  for (const auto& [i, j] : pairs) {
    out.estimate.push_back(estimate[i].T_world_camera);
    out.reference.push_back(reference[j].T_world_camera);
    out.estimate_times.push_back(estimate[i].t);
  }
  return out;
}

}  // namespace fr::recon
