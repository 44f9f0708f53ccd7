#include "remote_server/sources/depth_noise.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "core/camera_geometry.h"
#include "core/units.h"
#include "core/validate.h"

namespace fr {
namespace {

// The incidence angle at (u, v) from the exact depth's central differences; -1 when a
// neighbour is missing.
double IncidenceRad(const cv::Mat& z, const CameraIntrinsics& k, int u, int v) {
  if (u < 1 || v < 1 || u + 1 >= z.cols || v + 1 >= z.rows) return -1.0;
  auto point = [&](int uu, int vv) {
    const double d = z.at<float>(vv, uu);
    const Eigen::Vector2d x = PixelToNormalised(k, uu, vv);
    return cv::Vec3d(x.x() * d, x.y() * d, d);
  };
  for (const auto& [du, dv] : {std::pair{-1, 0}, {1, 0}, {0, -1}, {0, 1}}) {
    if (z.at<float>(v + dv, u + du) <= 0.0f) return -1.0;
  }
  const cv::Vec3d n = (point(u + 1, v) - point(u - 1, v)).cross(point(u, v + 1) - point(u, v - 1));
  const cv::Vec3d ray = point(u, v);
  const double nn = cv::norm(n), rn = cv::norm(ray);
  if (nn <= 0.0 || rn <= 0.0) return -1.0;
  return std::acos(std::min(1.0, std::abs(n.dot(ray)) / (nn * rn)));
}

}  // namespace

cv::Mat ApplyStructuredLightNoise(const cv::Mat& depth_m, const CameraIntrinsics& k,
                                  const DepthNoiseOptions& o, std::uint64_t seed,
                                  std::int64_t frame) {
  CV_Assert(depth_m.type() == CV_32FC1);
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                    static_cast<std::uint32_t>(frame), static_cast<std::uint32_t>(frame >> 32),
                    0x6e6f6973u};
  std::mt19937_64 rng(seq);
  std::normal_distribution<double> normal(0.0, 1.0);
  const double half_pi = kPi / 2;
  const double theta_max = DegToRad(o.grazing_limit_deg);
  const double fb = k.fx * o.baseline_m;
  cv::Mat out(depth_m.size(), CV_32FC1, cv::Scalar(0));
  for (int v = 0; v < depth_m.rows; ++v) {
    for (int u = 0; u < depth_m.cols; ++u) {
      // The same draws for every pixel, valid or not: a pixel's noise does not depend on its
      // neighbours' validity.
      const double nu = normal(rng), nv = normal(rng), nz = normal(rng);
      const float z = depth_m.at<float>(v, u);
      if (z <= 0.0f) continue;
      // 1. The far side of a discontinuity (and a pixel whose neighbours are missing).
      bool edge = false;
      for (const auto& [du, dv] : {std::pair{-1, 0}, {1, 0}, {0, -1}, {0, 1}}) {
        const int uu = u + du, vv = v + dv;
        if (uu < 0 || vv < 0 || uu >= depth_m.cols || vv >= depth_m.rows) continue;
        const float zn = depth_m.at<float>(vv, uu);
        edge = edge || zn <= 0.0f || z - zn > o.edge_jump_m + 0.04 * z;
      }
      if (edge) continue;
      const double theta = IncidenceRad(depth_m, k, u, v);
      if (theta < 0.0 || theta > theta_max) continue;
      const double slant = theta / (half_pi - theta);
      // 2. Lateral: the depth of a displaced pixel.
      const double sigma_l = 0.8 + 0.035 * slant;
      const int us =
          std::clamp(static_cast<int>(std::lround(u + sigma_l * nu)), 0, depth_m.cols - 1);
      const int vs =
          std::clamp(static_cast<int>(std::lround(v + sigma_l * nv)), 0, depth_m.rows - 1);
      const double zs = depth_m.at<float>(vs, us);
      if (zs <= 0.0) continue;
      // 3. Axial: Nguyen's σ_z was measured on real captures, whose depth was already
      // quantised; the quantisation of step 4 (uniform, variance q²/12) is taken out of it so
      // that the total spread is σ_z, not more.
      const double sigma_z =
          0.0012 + 0.0019 * (zs - 0.4) * (zs - 0.4) + 0.0001 / std::sqrt(zs) * slant * slant;
      const double q = zs * zs / (fb * o.disparity_steps_px);
      const double sigma_a = std::sqrt(std::max(0.0, sigma_z * sigma_z - q * q / 12.0));
      const double zn = zs + sigma_a * nz;
      if (zn < o.min_range_m) continue;
      // 4. Disparity quantisation.
      const double d = std::round(fb / zn * o.disparity_steps_px) / o.disparity_steps_px;
      if (d <= 0.0) continue;
      out.at<float>(v, u) = static_cast<float>(fb / d);
    }
  }
  return out;
}

Status DepthNoiseOptions::Validate() const {
  FR_RETURN_IF_ERROR(RequirePositive("noise.baseline_m", baseline_m));
  FR_RETURN_IF_ERROR(RequirePositive("noise.disparity_steps_px", disparity_steps_px));
  FR_RETURN_IF_ERROR(RequireInRange("noise.grazing_limit_deg", grazing_limit_deg, 0.0, 90.0));
  FR_RETURN_IF_ERROR(RequireNonNegative("noise.min_range_m", min_range_m));
  return RequirePositive("noise.edge_jump_m", edge_jump_m);
}

}  // namespace fr
