#include "remote_server/sources/depth_noise.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Geometry>
#include <boost/random/normal_distribution.hpp>

#include "core/camera_geometry.h"
#include "core/splitmix64.h"
#include "core/units.h"
#include "core/validate.h"

namespace fr {

cv::Mat ApplyStructuredLightNoise(const cv::Mat& depth_m, const CameraIntrinsics& k,
                                  const DepthNoiseOptions& o, std::uint64_t seed,
                                  std::int64_t frame) {
  cv::Mat out(depth_m.size(), CV_32FC1, cv::Scalar(0));
  ApplyStructuredLightNoiseToRows(depth_m, k, o, seed, frame, 0, depth_m.rows, &out);
  return out;
}

// A tighter kernel than the cv::Mat::at / cv::Vec3d / std::mt19937_64 version it replaced (row
// pointers, the rays' normalised coordinates per column and row, border pixels skipped at once,
// Boost's ziggurat drawing only for pixels that keep a depth): BM_StructuredLightNoise 59.5 and
// 66.7 → 30.1 and 31.3 ms on one thread (old and new builds alternating, two runs of five).
void ApplyStructuredLightNoiseToRows(const cv::Mat& depth_m, const CameraIntrinsics& k,
                                     const DepthNoiseOptions& o, std::uint64_t seed,
                                     std::int64_t frame, int row_begin, int row_end, cv::Mat* out) {
  CV_Assert(depth_m.type() == CV_32FC1);
  CV_Assert(out->type() == CV_32FC1 && out->size() == depth_m.size());
  CV_Assert(0 <= row_begin && row_begin <= row_end && row_end <= depth_m.rows);
  const int cols = depth_m.cols, rows = depth_m.rows;
  const std::uint64_t key = SplitMix64::Stream(seed, 0x6e6f6973u)() ^
                            SplitMix64::Finalise(static_cast<std::uint64_t>(frame));
  // Boost's normal is the ziggurat (Marsaglia & Tsang 2000): a multiply and a compare for most
  // draws, where Box–Muller's log, sqrt and sincos were a third of this kernel.
  boost::random::normal_distribution<double> normal;
  const double half_pi = kPi / 2;
  const double theta_max = DegToRad(o.grazing_limit_deg);
  const double fb = k.fx * o.baseline_m;
  // The ray through pixel (u, v) is (x[u], y[v], 1).
  std::vector<double> x(cols);
  for (int u = 0; u < cols; ++u) x[u] = PixelToNormalised(k, u, 0).x();
  auto y = [&](int v) { return PixelToNormalised(k, 0, v).y(); };
  for (int v = row_begin; v < row_end; ++v) {
    float* out_row = out->ptr<float>(v);
    std::fill(out_row, out_row + cols, 0.0f);
    // Border pixels have no incidence angle (central differences), hence no depth.
    if (v == 0 || v + 1 >= rows) continue;
    const float* up = depth_m.ptr<float>(v - 1);
    const float* row = depth_m.ptr<float>(v);
    const float* down = depth_m.ptr<float>(v + 1);
    const double y_up = y(v - 1), y_mid = y(v), y_down = y(v + 1);
    for (int u = 1; u + 1 < cols; ++u) {
      const double z = row[u];
      if (z <= 0.0) continue;
      // 1. The far side of a discontinuity (and a pixel whose neighbours are missing).
      const double zl = row[u - 1], zr = row[u + 1], zu = up[u], zd = down[u];
      if (zl <= 0.0 || zr <= 0.0 || zu <= 0.0 || zd <= 0.0) continue;
      const double jump = o.edge_jump_m + 0.04 * z;
      if (z - zl > jump || z - zr > jump || z - zu > jump || z - zd > jump) continue;
      // The incidence angle from the exact depth's central differences.
      const Eigen::Vector3d du(x[u + 1] * zr - x[u - 1] * zl, y_mid * (zr - zl), zr - zl);
      const Eigen::Vector3d dv(x[u] * (zd - zu), y_down * zd - y_up * zu, zd - zu);
      const Eigen::Vector3d n = du.cross(dv);
      const Eigen::Vector3d ray(x[u] * z, y_mid * z, z);
      const double nn = n.norm(), rn = ray.norm();
      if (nn <= 0.0) continue;
      const double theta = std::acos(std::min(1.0, std::abs(n.dot(ray)) / (nn * rn)));
      if (theta > theta_max) continue;
      const double slant = theta / (half_pi - theta);
      SplitMix64 rng = SplitMix64::Stream(key, static_cast<std::uint64_t>(v) * cols + u);
      // 2. Lateral: the depth of a displaced pixel.
      const double nu = normal(rng), nv = normal(rng);
      const double sigma_l = 0.8 + 0.035 * slant;
      const int us = std::clamp(static_cast<int>(std::lround(u + sigma_l * nu)), 0, cols - 1);
      const int vs = std::clamp(static_cast<int>(std::lround(v + sigma_l * nv)), 0, rows - 1);
      const double zs = depth_m.ptr<float>(vs)[us];
      if (zs <= 0.0) continue;
      // 3. Axial: Nguyen's σ_z was measured on real captures, whose depth was already
      // quantised; the quantisation of step 4 (uniform, variance q²/12) is taken out of it so
      // that the total spread is σ_z, not more.
      const double sigma_z =
          0.0012 + 0.0019 * (zs - 0.4) * (zs - 0.4) + 0.0001 / std::sqrt(zs) * slant * slant;
      const double q = zs * zs / (fb * o.disparity_steps_px);
      const double sigma_a = std::sqrt(std::max(0.0, sigma_z * sigma_z - q * q / 12.0));
      const double nz = normal(rng);
      const double zn = zs + sigma_a * nz;
      if (zn < o.min_range_m) continue;
      // 4. Disparity quantisation.
      const double d = std::round(fb / zn * o.disparity_steps_px) / o.disparity_steps_px;
      if (d <= 0.0) continue;
      out_row[u] = static_cast<float>(fb / d);
    }
  }
}

Status DepthNoiseOptions::Validate() const {
  FR_RETURN_IF_ERROR(RequirePositive("noise.baseline_m", baseline_m));
  FR_RETURN_IF_ERROR(RequirePositive("noise.disparity_steps_px", disparity_steps_px));
  FR_RETURN_IF_ERROR(RequireInRange("noise.grazing_limit_deg", grazing_limit_deg, 0.0, 90.0));
  FR_RETURN_IF_ERROR(RequireNonNegative("noise.min_range_m", min_range_m));
  return RequirePositive("noise.edge_jump_m", edge_jump_m);
}

}  // namespace fr
