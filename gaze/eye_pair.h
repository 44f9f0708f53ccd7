// One gaze from a binocular tracker's two eyes, whichever of them it sees.
#pragma once

#include <optional>

#include <Eigen/Geometry>

namespace fr::gaze {

struct EyePairSample {
  Eigen::Vector3f direction = Eigen::Vector3f::UnitZ();  // unit
  Eigen::Vector3f origin = Eigen::Vector3f::Zero();      // metres; zero when not logged
};

// Both eyes valid: the mean of their unit directions (normalised) and of their origins. One eye
// valid: that eye's direction turned by the rotation that took it onto the pair's mean at the
// last binocular sample, and its origin moved by the offset it had then — so that losing an eye
// does not move the gaze by half the vergence angle (1–2° at a metre), which the event detector
// would take for a small saccade and the truth for an error. Before any binocular sample (an
// eye lost throughout) the valid eye stands for the pair as it is. Neither eye: nothing.
// Samples are given in time order; the state is the last binocular relation.
class CyclopeanGaze {
 public:
  std::optional<EyePairSample> Combine(const std::optional<Eigen::Vector3f>& left,
                                       const std::optional<Eigen::Vector3f>& right,
                                       const std::optional<Eigen::Vector3f>& left_origin,
                                       const std::optional<Eigen::Vector3f>& right_origin);

 private:
  std::optional<Eigen::Quaternionf> eye_to_pair_[2];  // left, right
  Eigen::Vector3f origin_offset_[2] = {Eigen::Vector3f::Zero(), Eigen::Vector3f::Zero()};
};

}  // namespace fr::gaze
