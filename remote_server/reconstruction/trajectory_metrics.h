// Trajectory accuracy as the TUM RGB-D benchmark defines it (Sturm et al. 2012):
//   ATE: RMSE of the translational differences after the rigid (Horn/Umeyama, no scale)
//        alignment of the estimate to the ground truth;
//   RPE: RMSE of the translational / rotational drift of relative motions over `delta` frames.
#pragma once

#include <vector>

#include <Eigen/Geometry>

#include "core/status.h"
#include "remote_server/sources/dataset_io.h"

namespace fr::recon {

struct TrajectoryError {
  std::size_t poses = 0;
  double ate_rmse_m = 0, ate_mean_m = 0, ate_median_m = 0, ate_max_m = 0;
  double rpe_translation_rmse_m = 0, rpe_rotation_rmse_deg = 0;  // per `delta` frames
  Eigen::Isometry3d alignment = Eigen::Isometry3d::Identity();   // truth ≈ alignment · estimate
};

// `estimate` and `truth` are index-aligned camera-to-world poses (at least 3).
StatusOr<TrajectoryError> CompareTrajectories(const std::vector<Eigen::Isometry3d>& estimate,
                                              const std::vector<Eigen::Isometry3d>& truth,
                                              int rpe_delta = 1);

// Pairs two timestamped trajectories as the TUM benchmark's associate.py does: every estimate
// sample with the reference sample nearest in time, kept when they are at most `max_gap_s` apart;
// greedily by smallest gap first, so that no sample of either is used twice. The pairs come out
// in the estimate's time order, index-aligned for CompareTrajectories.
struct AssociatedTrajectories {
  std::vector<Eigen::Isometry3d> estimate, reference;
  std::vector<double> estimate_times;
};
AssociatedTrajectories AssociateByTime(const std::vector<dataset_io::StampedPose>& estimate,
                                       const std::vector<dataset_io::StampedPose>& reference,
                                       double max_gap_s);

}  // namespace fr::recon
