// Angles between gaze directions, moving along the unit sphere, and velocities fitted there:
// the one place for them.
// All directions are unit vectors; all angles in this file are degrees.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Geometry>

#include "core/units.h"

namespace fr::gaze {

inline constexpr double kDegPerRad = RadToDeg(1.0);

// The angle between two unit vectors (atan2 form: accurate for small angles, unlike acos).
inline double AngleDeg(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  return std::atan2(static_cast<double>(a.cross(b).norm()), static_cast<double>(a.dot(b))) *
         kDegPerRad;
}

// Spherical interpolation between unit vectors, t in [0, 1].
inline Eigen::Vector3f Slerp(const Eigen::Vector3f& a, const Eigen::Vector3f& b, float t) {
  const float angle = static_cast<float>(AngleDeg(a, b) / kDegPerRad);
  if (angle < 1e-6f) return a;
  return ((std::sin((1 - t) * angle) * a + std::sin(t * angle) * b) / std::sin(angle)).normalized();
}

// `from` turned by `angle_deg` along the great circle towards `towards` (which may be `from`
// itself: then `from`). Negative angles turn away.
inline Eigen::Vector3f Rotate(const Eigen::Vector3f& from, const Eigen::Vector3f& towards,
                              double angle_deg) {
  Eigen::Vector3f axis = from.cross(towards);
  const float n = axis.norm();
  if (n < 1e-9f) return from;
  axis /= n;
  const float a = static_cast<float>(angle_deg / kDegPerRad);
  // Rodrigues with axis ⟂ from.
  return (std::cos(a) * from + std::sin(a) * axis.cross(from)).normalized();
}

// The speed (degrees per second) of the least-squares line through directions d[k] at times
// t[k], fitted in the tangent plane at `at` (0 for fewer than two samples or no time spread).
double FittedSpeedDegS(const std::vector<double>& t, const std::vector<Eigen::Vector3f>& d,
                       const Eigen::Vector3f& at);
// The same fit's angular velocity as a 2-vector (deg/s) in the tangent basis (e1, e2) at `at`.
Eigen::Vector2d FittedVelocityDegS(const std::vector<double>& t,
                                   const std::vector<Eigen::Vector3f>& d, const Eigen::Vector3f& at,
                                   const Eigen::Vector3f& e1, const Eigen::Vector3f& e2);
// A tangent-plane basis at the unit vector d; the log and exp maps there (tangent in degrees).
void TangentBasis(const Eigen::Vector3f& d, Eigen::Vector3f* e1, Eigen::Vector3f* e2);
Eigen::Vector2d LogMapDeg(const Eigen::Vector3f& d, const Eigen::Vector3f& e1,
                          const Eigen::Vector3f& e2, const Eigen::Vector3f& v);
Eigen::Vector3f ExpMapDeg(const Eigen::Vector3f& d, const Eigen::Vector3f& e1,
                          const Eigen::Vector3f& e2, const Eigen::Vector2d& w);

}  // namespace fr::gaze
