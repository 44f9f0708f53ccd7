#include "core/camera_geometry.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/LU>

namespace fr {

Eigen::Vector2d DistortNormalised(const CameraIntrinsics& k, const Eigen::Vector2d& p) {
  const double x = p.x(), y = p.y();
  const double r2 = x * x + y * y;
  const double radial = 1 + k.k1 * r2 + k.k2 * r2 * r2;
  return {x * radial + 2 * k.p1 * x * y + k.p2 * (r2 + 2 * x * x),
          y * radial + k.p1 * (r2 + 2 * y * y) + 2 * k.p2 * x * y};
}

double MaxValidRadius2(const CameraIntrinsics& k) {
  // Smallest positive root of 1 + 3 k1 s + 5 k2 s² (s = r²).
  const double a = 5 * k.k2, b = 3 * k.k1;
  double s = std::numeric_limits<double>::infinity();
  if (std::abs(a) < 1e-15) {
    if (b < 0) s = -1 / b;
  } else {
    const double disc = b * b - 4 * a;
    if (disc >= 0) {
      for (double root : {(-b - std::sqrt(disc)) / (2 * a), (-b + std::sqrt(disc)) / (2 * a)}) {
        if (root > 0) s = std::min(s, root);
      }
    }
  }
  return s;
}

std::optional<Eigen::Vector2d> UndistortNormalised(const CameraIntrinsics& k,
                                                   const Eigen::Vector2d& xd) {
  const double max_r2 = MaxValidRadius2(k);
  Eigen::Vector2d x = xd;
  for (int it = 0; it < 30; ++it) {
    const Eigen::Vector2d residual = DistortNormalised(k, x) - xd;
    if (residual.squaredNorm() < 1e-24) break;
    // Jacobian of the model at x.
    const double u = x.x(), v = x.y(), r2 = u * u + v * v;
    const double radial = 1 + k.k1 * r2 + k.k2 * r2 * r2;
    const double dradial = 2 * k.k1 + 4 * k.k2 * r2;  // d radial / d(x or y), divided by x or y
    Eigen::Matrix2d J;
    J << radial + u * u * dradial + 2 * k.p1 * v + 6 * k.p2 * u,
        u * v * dradial + 2 * k.p1 * u + 2 * k.p2 * v,
        u * v * dradial + 2 * k.p1 * u + 2 * k.p2 * v,
        radial + v * v * dradial + 6 * k.p1 * v + 2 * k.p2 * u;
    const double det = J.determinant();
    if (!(std::abs(det) > 1e-12)) return std::nullopt;
    x -= J.inverse() * residual;
    // Keep the iterate inside the one-to-one region (a step past the fold would converge to
    // the other, folded preimage).
    const double n2 = x.squaredNorm();
    if (n2 >= max_r2) x *= std::sqrt(0.999 * max_r2 / n2);
  }
  if ((DistortNormalised(k, x) - xd).norm() > 1e-9 || x.squaredNorm() >= max_r2) {
    return std::nullopt;
  }
  return x;
}

RayTable::RayTable(const CameraIntrinsics& k) : intrinsics_(k) {
  const std::size_t n = static_cast<std::size_t>(std::max(0, k.width)) *
                        static_cast<std::size_t>(std::max(0, k.height));
  ray_x_.resize(n);
  ray_y_.resize(n);
  valid_.assign(n, 1);
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      // Double here, float in the table: the same ray the float pinhole gives to < 1e-7.
      Eigen::Vector2d x = PixelToNormalised(k, u, v);
      const std::size_t i = Index(u, v);
      if (k.HasDistortion()) {
        const auto undistorted = UndistortNormalised(k, x);
        if (!undistorted) {
          valid_[i] = 0;
          ray_x_[i] = ray_y_[i] = 0.0f;
          continue;
        }
        x = *undistorted;
      }
      ray_x_[i] = static_cast<float>(x.x());
      ray_y_[i] = static_cast<float>(x.y());
    }
  }
}

}  // namespace fr
