#include "gaze/angles.h"

namespace fr::gaze {

void TangentBasis(const Eigen::Vector3f& d, Eigen::Vector3f* e1, Eigen::Vector3f* e2) {
  const Eigen::Vector3f helper =
      std::abs(d.x()) < 0.9f ? Eigen::Vector3f::UnitX() : Eigen::Vector3f::UnitY();
  *e1 = d.cross(helper).normalized();
  *e2 = d.cross(*e1).normalized();
}

Eigen::Vector2d LogMapDeg(const Eigen::Vector3f& d, const Eigen::Vector3f& e1,
                          const Eigen::Vector3f& e2, const Eigen::Vector3f& v) {
  const double angle = AngleDeg(d, v);
  Eigen::Vector3f t = v - v.dot(d) * d;
  const float n = t.norm();
  if (n < 1e-9f) return Eigen::Vector2d::Zero();
  t /= n;
  return angle * Eigen::Vector2d(t.dot(e1), t.dot(e2));
}

Eigen::Vector3f ExpMapDeg(const Eigen::Vector3f& d, const Eigen::Vector3f& e1,
                          const Eigen::Vector3f& e2, const Eigen::Vector2d& w) {
  const double angle = w.norm();
  if (angle < 1e-9) return d;
  const Eigen::Vector3f t =
      static_cast<float>(w.x() / angle) * e1 + static_cast<float>(w.y() / angle) * e2;
  const float a = static_cast<float>(angle / kDegPerRad);
  return (std::cos(a) * d + std::sin(a) * t).normalized();
}

Eigen::Vector2d FittedVelocityDegS(const std::vector<double>& t,
                                   const std::vector<Eigen::Vector3f>& d, const Eigen::Vector3f& at,
                                   const Eigen::Vector3f& e1, const Eigen::Vector3f& e2) {
  const std::size_t n = std::min(t.size(), d.size());
  if (n < 2) return Eigen::Vector2d::Zero();
  double st = 0, stt = 0;
  Eigen::Vector2d sx = Eigen::Vector2d::Zero(), stx = Eigen::Vector2d::Zero();
  const double t0 = t[n - 1];  // centred near the data: no cancellation
  for (std::size_t k = 0; k < n; ++k) {
    const double tk = t[k] - t0;
    const Eigen::Vector2d x = LogMapDeg(at, e1, e2, d[k]);
    st += tk;
    stt += tk * tk;
    sx += x;
    stx += tk * x;
  }
  const double det = static_cast<double>(n) * stt - st * st;
  if (det <= 1e-15) return Eigen::Vector2d::Zero();
  return (static_cast<double>(n) * stx - st * sx) / det;
}

double FittedSpeedDegS(const std::vector<double>& t, const std::vector<Eigen::Vector3f>& d,
                       const Eigen::Vector3f& at) {
  Eigen::Vector3f e1, e2;
  TangentBasis(at, &e1, &e2);
  return FittedVelocityDegS(t, d, at, e1, e2).norm();
}

}  // namespace fr::gaze
