// Small operations written out for per-pixel and per-surfel loops. GCC 12 leaves Eigen's fixed
// 3×3·3 product and std::lround as out-of-line calls there (perf, reconstruction_bench:
// Eigen's generic_product_impl 4.9 % and __lroundf 3.2 % of BM_PredictStable; 2.9 % and 4.1 % of
// rgbd_log fuse before the tracker used these).
#pragma once

#include <Eigen/Core>

namespace fr {

// R·v.
inline Eigen::Vector3f Rotate(const Eigen::Matrix3f& R, float x, float y, float z) {
  return {R(0, 0) * x + R(0, 1) * y + R(0, 2) * z, R(1, 0) * x + R(1, 1) * y + R(1, 2) * z,
          R(2, 0) * x + R(2, 1) * y + R(2, 2) * z};
}
inline Eigen::Vector3f Rotate(const Eigen::Matrix3f& R, const Eigen::Vector3f& v) {
  return Rotate(R, v.x(), v.y(), v.z());
}

// The nearest integer, halves away from zero (std::lround's rule) for |x| < 2^22.
inline int RoundToInt(float x) { return static_cast<int>(x >= 0.0f ? x + 0.5f : x - 0.5f); }

}  // namespace fr
