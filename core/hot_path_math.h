// Small operations written out for per-pixel and per-surfel loops. GCC 12 leaves Eigen's fixed
// 3×3·3 product and std::lround as out-of-line calls there (perf, reconstruction_bench:
// Eigen's generic_product_impl 4.9 % and __lroundf 3.2 % of BM_PredictStable; 2.9 % and 4.1 % of
// rgbd_log fuse before the tracker used these).
#pragma once

#include <cmath>
#include <cstdint>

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
// The same for doubles, |x| < 2^31 (std::lround and std::round were 5.1 % and 3.9 % of
// BM_StructuredLightNoise, libm calls).
inline int RoundToInt(double x) { return static_cast<int>(x >= 0.0 ? x + 0.5 : x - 0.5); }

// acos(x) for x in [0, 1], within 2e-8 rad: √(1 − x) times a degree-7 polynomial
// (Abramowitz & Stegun 4.4.46). glibc's acos was 13.6 % of BM_StructuredLightNoise (perf).
inline double AcosOfUnit(double x) {
  const double p =
      ((((((-0.0012624911 * x + 0.0066700901) * x - 0.0170881256) * x + 0.0308918810) * x -
         0.0501743046) *
            x +
        0.0889789874) *
           x -
       0.2145988016) *
          x +
      1.5707963050;
  return std::sqrt(1.0 - x) * p;
}

}  // namespace fr
