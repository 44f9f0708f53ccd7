// Gaze: the eye position H and unit gaze direction, world frame, metres.
#pragma once

#include <Eigen/Core>

namespace fr::foveation {

struct Gaze {
  Eigen::Vector3f origin_m = Eigen::Vector3f::Zero();    // H, the eye (world frame)
  Eigen::Vector3f direction = Eigen::Vector3f::UnitZ();  // unit vector along the gaze ray L
};

}  // namespace fr::foveation
