// Gaze: the eye position H and unit gaze direction, world frame, metres.
#pragma once

#include <Eigen/Core>

namespace fr::foveation {

struct Gaze {
  Eigen::Vector3f origin_m = Eigen::Vector3f::Zero();    // H, the eye (world frame)
  Eigen::Vector3f direction = Eigen::Vector3f::UnitZ();  // unit vector along the gaze ray L
  // How far (degrees) the true gaze may be from `direction` when the frame is shown: the client's
  // prediction uncertainty (gaze/gaze_predictor.h). The fovea and parafovea cones are widened by
  // it (WidenedBoundsDeg); their voxel sizes stay those of the unwidened regions.
  double uncertainty_deg = 0.0;
};

}  // namespace fr::foveation
