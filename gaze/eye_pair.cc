#include "gaze/eye_pair.h"

namespace fr::gaze {

std::optional<EyePairSample> CyclopeanGaze::Combine(
    const std::optional<Eigen::Vector3f>& left, const std::optional<Eigen::Vector3f>& right,
    const std::optional<Eigen::Vector3f>& left_origin,
    const std::optional<Eigen::Vector3f>& right_origin) {
  const std::optional<Eigen::Vector3f>* direction[2] = {&left, &right};
  const std::optional<Eigen::Vector3f>* origin[2] = {&left_origin, &right_origin};
  if (left && right) {
    const Eigen::Vector3f mean = *left + *right;
    if (!(mean.norm() > 1e-6f)) return std::nullopt;  // opposite directions: no gaze
    EyePairSample pair;
    pair.direction = mean.normalized();
    if (left_origin && right_origin) pair.origin = 0.5f * (*left_origin + *right_origin);
    for (int e = 0; e < 2; ++e) {
      eye_to_pair_[e] = Eigen::Quaternionf::FromTwoVectors(**direction[e], pair.direction);
      if (*origin[e]) origin_offset_[e] = pair.origin - **origin[e];
    }
    return pair;
  }
  for (int e = 0; e < 2; ++e) {
    if (!*direction[e]) continue;
    EyePairSample pair;
    pair.direction = eye_to_pair_[e] ? (*eye_to_pair_[e] * **direction[e]).normalized()
                                     : direction[e]->value().normalized();
    if (*origin[e]) pair.origin = **origin[e] + origin_offset_[e];
    return pair;
  }
  return std::nullopt;
}

}  // namespace fr::gaze
