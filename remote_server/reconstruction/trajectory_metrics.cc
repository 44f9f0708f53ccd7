#include "remote_server/reconstruction/trajectory_metrics.h"

#include <algorithm>
#include <cmath>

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

}  // namespace fr::recon
