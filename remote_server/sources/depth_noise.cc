#include "remote_server/sources/depth_noise.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Geometry>
#include <boost/random/normal_distribution.hpp>

#include "core/camera_geometry.h"
#include "core/hot_path_math.h"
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
// Then the libm calls written out (acos, lround, round: 22.6 % of it in perf), one square root
// for the incidence angle's cosine instead of two, and the quantisation's constants folded.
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
  // Disparity in 1/steps pixels is fb·steps / z: the quantised depth is fb·steps / round(that).
  const float fb_steps = static_cast<float>(fb * o.disparity_steps_px);
  const float inv_fb_steps = 1.0f / fb_steps;
  const float min_range_m = static_cast<float>(o.min_range_m);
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
      const double nn_rn = n.squaredNorm() * ray.squaredNorm();
      if (nn_rn <= 0.0) continue;
      const double theta = AcosOfUnit(std::min(1.0, std::abs(n.dot(ray)) / std::sqrt(nn_rn)));
      if (theta > theta_max) continue;
      const double slant = theta / (half_pi - theta);
      SplitMix64 rng = SplitMix64::Stream(key, static_cast<std::uint64_t>(v) * cols + u);
      // 2. Lateral: the depth of a displaced pixel.
      const double nu = normal(rng), nv = normal(rng);
      const double sigma_l = 0.8 + 0.035 * slant;
      const int us = std::clamp(RoundToInt(u + sigma_l * nu), 0, cols - 1);
      const int vs = std::clamp(RoundToInt(v + sigma_l * nv), 0, rows - 1);
      const float zs = depth_m.ptr<float>(vs)[us];
      if (zs <= 0.0f) continue;
      // 3. Axial: Nguyen's σ_z was measured on real captures, whose depth was already
      // quantised; the quantisation of step 4 (uniform, variance q²/12) is taken out of it so
      // that the total spread is σ_z, not more. (In float, as the depth is: the square roots
      // and divisions of this tail were half of the kernel in double.)
      const float slant_f = static_cast<float>(slant);
      const float sigma_z = 0.0012f + 0.0019f * (zs - 0.4f) * (zs - 0.4f) +
                            0.0001f / std::sqrt(zs) * slant_f * slant_f;
      const float q = zs * zs * inv_fb_steps;
      const float sigma_a = std::sqrt(std::max(0.0f, sigma_z * sigma_z - q * q * (1.0f / 12.0f)));
      const float nz = static_cast<float>(normal(rng));
      const float zn = zs + sigma_a * nz;
      if (zn < min_range_m || zn < 1e-3f) continue;  // (1 mm: the disparity stays finite)
      // 4. Disparity quantisation (zn > 0 here, so rounding is + 0.5 and truncation).
      const float steps = static_cast<float>(static_cast<std::int32_t>(fb_steps / zn + 0.5f));
      if (steps <= 0.0f) continue;
      out_row[u] = fb_steps / steps;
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
