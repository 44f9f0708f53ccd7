#include "remote_server/sources/lens_distortion.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/LU>
#include <opencv2/imgproc.hpp>

namespace fr {
namespace {

bool SameCamera(const CameraIntrinsics& a, const CameraIntrinsics& b) {
  return a.width == b.width && a.height == b.height && a.fx == b.fx && a.fy == b.fy &&
         a.cx == b.cx && a.cy == b.cy && a.k1 == b.k1 && a.k2 == b.k2 && a.p1 == b.p1 &&
         a.p2 == b.p2;
}

}  // namespace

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

RgbdFrame LensUndistorter::Apply(const RgbdFrame& frame) {
  CameraIntrinsics k = frame.intrinsics;
  k.width = frame.width();
  k.height = frame.height();
  if (!k.HasDistortion()) return frame;
  if (!built_ || !SameCamera(k, maps_for_)) {
    map_x_.create(k.height, k.width, CV_32FC1);
    map_y_.create(k.height, k.width, CV_32FC1);
    const double max_r2 = MaxValidRadius2(k);
    for (int v = 0; v < k.height; ++v) {
      float* mx = map_x_.ptr<float>(v);
      float* my = map_y_.ptr<float>(v);
      for (int u = 0; u < k.width; ++u) {
        const Eigen::Vector2d x((u - k.cx) / k.fx, (v - k.cy) / k.fy);
        if (x.squaredNorm() >= max_r2) {
          mx[u] = my[u] = -1.0f;  // outside the model: the border value
          continue;
        }
        const Eigen::Vector2d d = DistortNormalised(k, x);
        mx[u] = static_cast<float>(d.x() * k.fx + k.cx);
        my[u] = static_cast<float>(d.y() * k.fy + k.cy);
      }
    }
    maps_for_ = k;
    built_ = true;
  }
  RgbdFrame out = frame;
  // New images: the copy's headers share the input's pixels, and remap must not write there.
  out.depth_m = cv::Mat();
  out.rgb = cv::Mat();
  // Pixels imaged outside the sensor have no depth (0) and black colour.
  cv::remap(frame.depth_m, out.depth_m, map_x_, map_y_, cv::INTER_NEAREST, cv::BORDER_CONSTANT,
            cv::Scalar(0));
  if (!frame.rgb.empty()) {
    cv::remap(frame.rgb, out.rgb, map_x_, map_y_, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
              cv::Scalar::all(0));
  }
  out.intrinsics.k1 = out.intrinsics.k2 = out.intrinsics.p1 = out.intrinsics.p2 = 0.0;
  return out;
}

}  // namespace fr
