#include "remote_server/reconstruction/frame_pyramid.h"

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/camera_geometry.h"
#include "core/validate.h"

namespace fr::recon {
namespace {

// The pyramid is built on pinhole-grid frames (SurfelFusion undistorts them first).
cv::Mat VertexMap(const cv::Mat& depth, const CameraIntrinsics& k, float max_depth) {
  cv::Mat vertex(depth.size(), CV_32FC3, cv::Scalar::all(0));
  const PinholeProjection camera(k);
  for (int v = 0; v < depth.rows; ++v) {
    const float* d = depth.ptr<float>(v);
    cv::Vec3f* out = vertex.ptr<cv::Vec3f>(v);
    for (int u = 0; u < depth.cols; ++u) {
      const float z = d[u];
      if (!(z > 0.0f) || z > max_depth) continue;
      const Eigen::Vector3f p = camera.Unproject(static_cast<float>(u), static_cast<float>(v), z);
      out[u] = cv::Vec3f(p.x(), p.y(), p.z());
    }
  }
  return vertex;
}

cv::Mat HalveDepth(const cv::Mat& depth, float tolerance) {
  cv::Mat out(depth.rows / 2, depth.cols / 2, CV_32FC1, cv::Scalar(0));
  for (int v = 0; v < out.rows; ++v) {
    const float* r0 = depth.ptr<float>(2 * v);
    const float* r1 = depth.ptr<float>(2 * v + 1);
    float* o = out.ptr<float>(v);
    for (int u = 0; u < out.cols; ++u) {
      const float d[4] = {r0[2 * u], r0[2 * u + 1], r1[2 * u], r1[2 * u + 1]};
      float ref = 0.0f;
      for (float x : d) {
        if (x > 0.0f) {
          ref = x;
          break;
        }
      }
      if (ref == 0.0f) continue;
      float sum = 0.0f;
      int n = 0;
      for (float x : d) {
        if (x > 0.0f && std::fabs(x - ref) < tolerance) sum += x, ++n;
      }
      o[u] = sum / n;
    }
  }
  return out;
}

// Missing depth (0) stays missing and takes no part: its range distance to any real depth is
// metres, many σ, so its weight vanishes.
cv::Mat BilateralInDepth(const cv::Mat& depth_m, const FramePyramidOptions& o) {
  cv::Mat filtered;
  cv::bilateralFilter(depth_m, filtered, 2 * o.bilateral_radius_px + 1, o.bilateral_sigma_depth_m,
                      o.bilateral_sigma_space_px);
  filtered.setTo(0.0f, depth_m <= 0.0f);
  return filtered;
}

// The same filter on w = 1/z, with σ_w = σ_ref / z_ref² · f_ref / f: a depth z then sees
// σ_z ≈ z² σ_w = σ_ref (z / z_ref)² (f_ref / f), the growth of a disparity sensor's noise and
// steps. Missing depth becomes w = -1, at least 1 m⁻¹ from any depth (over 30 σ_w at the
// default, 0.015 m⁻¹ at 525 px), so it still takes no part.
cv::Mat BilateralInDisparity(const cv::Mat& depth_m, double fx, const FramePyramidOptions& o) {
  const cv::Mat valid = depth_m > 0.0f;  // NaN and negative depths are missing too
  const cv::Mat missing = ~valid;
  cv::Mat inverse;
  cv::divide(1.0, depth_m, inverse);
  inverse.setTo(-1.0f, missing);
  const double sigma_inverse = o.bilateral_sigma_depth_m /
                               (kBilateralReferenceDepthM * kBilateralReferenceDepthM) *
                               (kBilateralReferenceFocalPx / fx);
  cv::Mat filtered;
  cv::bilateralFilter(inverse, filtered, 2 * o.bilateral_radius_px + 1, sigma_inverse,
                      o.bilateral_sigma_space_px);
  cv::Mat depth;
  cv::divide(1.0, filtered, depth);
  depth.setTo(0.0f, missing | (filtered <= 0.0f));
  return depth;
}

}  // namespace

CameraIntrinsics HalveIntrinsics(const CameraIntrinsics& k) {
  CameraIntrinsics h = k;
  h.width = k.width / 2;
  h.height = k.height / 2;
  h.fx = k.fx / 2;
  h.fy = k.fy / 2;
  // Pixel centres: a level-0 pixel u maps to (u - 0.5) / 2 on the halved grid.
  h.cx = (k.cx - 0.5) / 2;
  h.cy = (k.cy - 0.5) / 2;
  return h;
}

void ComputeNormalMap(const cv::Mat& vertex, float max_jump, cv::Mat* normal) {
  normal->create(vertex.size(), CV_32FC3);
  normal->setTo(cv::Scalar::all(0));
  for (int v = 1; v + 1 < vertex.rows; ++v) {
    const cv::Vec3f* up = vertex.ptr<cv::Vec3f>(v - 1);
    const cv::Vec3f* mid = vertex.ptr<cv::Vec3f>(v);
    const cv::Vec3f* down = vertex.ptr<cv::Vec3f>(v + 1);
    cv::Vec3f* out = normal->ptr<cv::Vec3f>(v);
    for (int u = 1; u + 1 < vertex.cols; ++u) {
      const cv::Vec3f& c = mid[u];
      const cv::Vec3f &l = mid[u - 1], &r = mid[u + 1], &t = up[u], &b = down[u];
      if (c[2] == 0.0f || l[2] == 0.0f || r[2] == 0.0f || t[2] == 0.0f || b[2] == 0.0f) continue;
      const float lim = max_jump * c[2];
      if (std::fabs(l[2] - c[2]) > lim || std::fabs(r[2] - c[2]) > lim ||
          std::fabs(t[2] - c[2]) > lim || std::fabs(b[2] - c[2]) > lim) {
        continue;
      }
      cv::Vec3f n = (r - l).cross(b - t);
      const float len = std::sqrt(n.dot(n));  // cv::norm is an out-of-line generic call
      if (len <= 0.0f) continue;
      n /= len;
      if (n.dot(c) > 0.0f) n = -n;
      out[u] = n;
    }
  }
}

void ComputeGradients(const cv::Mat& intensity, cv::Mat* gx, cv::Mat* gy) {
  cv::Sobel(intensity, *gx, CV_32F, 1, 0, 3, 1.0 / 8.0, 0, cv::BORDER_REPLICATE);
  cv::Sobel(intensity, *gy, CV_32F, 0, 1, 3, 1.0 / 8.0, 0, cv::BORDER_REPLICATE);
}

FramePyramid BuildFramePyramid(const cv::Mat& depth_m, const cv::Mat& rgb,
                               const CameraIntrinsics& intrinsics, const FramePyramidOptions& o) {
  FramePyramid p;
  cv::Mat depth = depth_m;
  if (o.bilateral_sigma_depth_m > 0.0f) {
    depth = o.bilateral_range_follows_disparity ? BilateralInDisparity(depth_m, intrinsics.fx, o)
                                                : BilateralInDepth(depth_m, o);
  }
  cv::Mat intensity;
  if (!rgb.empty()) {
    cv::Mat grey;
    cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
    grey.convertTo(intensity, CV_32F, 1.0 / 255.0);
  } else {
    intensity = cv::Mat(depth_m.size(), CV_32FC1, cv::Scalar(0));
  }
  CameraIntrinsics k = intrinsics;
  for (int level = 0; level < std::max(1, o.levels); ++level) {
    if (level > 0) {
      if (depth.cols / 2 < o.min_level_width_px) break;
      depth = HalveDepth(depth, o.downsample_depth_tolerance_m);
      cv::Mat half;
      cv::resize(intensity, half, depth.size(), 0, 0, cv::INTER_AREA);
      intensity = half;
      k = HalveIntrinsics(k);
    }
    PyramidLevel l;
    l.intrinsics = k;
    l.vertex = VertexMap(depth, k, o.max_depth_m);
    ComputeNormalMap(l.vertex, o.normal_max_relative_jump, &l.normal);
    l.intensity = intensity;
    ComputeGradients(intensity, &l.grad_x, &l.grad_y);
    p.levels.push_back(std::move(l));
  }
  return p;
}

Status FramePyramidOptions::Validate() const {
  FR_RETURN_IF_ERROR(RequireInRange("pyramid.levels", levels, 1, 6));
  FR_RETURN_IF_ERROR(RequireInRange("pyramid.min_level_width_px", min_level_width_px, 1, 10000));
  FR_RETURN_IF_ERROR(RequirePositive("pyramid.max_depth_m", max_depth_m));
  FR_RETURN_IF_ERROR(
      RequirePositive("pyramid.downsample_depth_tolerance_m", downsample_depth_tolerance_m));
  FR_RETURN_IF_ERROR(RequirePositive("pyramid.normal_max_relative_jump", normal_max_relative_jump));
  FR_RETURN_IF_ERROR(
      RequireNonNegative("pyramid.bilateral_sigma_depth_m (0 = off)", bilateral_sigma_depth_m));
  FR_RETURN_IF_ERROR(RequirePositive("pyramid.bilateral_sigma_space_px", bilateral_sigma_space_px));
  return RequireInRange("pyramid.bilateral_radius_px", bilateral_radius_px, 0, 10);
}

}  // namespace fr::recon
