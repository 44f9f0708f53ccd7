#include "remote_server/sources/back_projection.h"

#include <cassert>
#include <cmath>
#include <limits>

#include "remote_server/sources/lens_distortion.h"

namespace fr {

BackProjector::BackProjector(const CameraIntrinsics& k) : intrinsics_(k) {
  const std::size_t n = static_cast<std::size_t>(k.width) * k.height;
  ray_x_.resize(n);
  ray_y_.resize(n);
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      Eigen::Vector2d x((u - k.cx) / k.fx, (v - k.cy) / k.fy);
      if (k.HasDistortion()) {
        // A pixel that no ray of the lens model reaches gives no point (NaN ray).
        x = UndistortNormalised(k, x).value_or(
            Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN()));
      }
      ray_x_[static_cast<std::size_t>(v) * k.width + u] = static_cast<float>(x.x());
      ray_y_[static_cast<std::size_t>(v) * k.width + u] = static_cast<float>(x.y());
    }
  }
}

void BackProjector::Project(const RgbdFrame& frame, const BackProjectionOptions& options,
                            PointCloud* out, std::vector<std::uint32_t>* pixels) const {
  if (pixels != nullptr) pixels->clear();
  assert(frame.width() == intrinsics_.width && frame.height() == intrinsics_.height);
  out->clear();
  const int stride = std::max(1, options.stride);
  out->reserve(static_cast<std::size_t>(frame.width() / stride + 1) *
               (frame.height() / stride + 1));
  const bool to_world = options.world_frame && frame.T_world_camera.has_value();
  Eigen::Matrix3f R = Eigen::Matrix3f::Identity();
  Eigen::Vector3f t = Eigen::Vector3f::Zero();
  if (to_world) {
    R = frame.T_world_camera->linear().cast<float>();
    t = frame.T_world_camera->translation().cast<float>();
  }
  for (int v = 0; v < frame.height(); v += stride) {
    const float* depth = frame.depth_m.ptr<float>(v);
    const auto* rgb = frame.rgb.ptr<cv::Vec3b>(v);
    const std::size_t row = static_cast<std::size_t>(v) * frame.width();
    for (int u = 0; u < frame.width(); u += stride) {
      const float d = depth[u];
      if (!(d > options.min_depth_m) || d > options.max_depth_m) continue;
      if (std::isnan(ray_x_[row + u])) continue;
      const Eigen::Vector3f p_cam(ray_x_[row + u] * d, ray_y_[row + u] * d, d);
      out->positions.push_back(to_world ? Eigen::Vector3f(R * p_cam + t) : p_cam);
      out->colours_rgb.push_back({rgb[u][0], rgb[u][1], rgb[u][2]});
      if (pixels != nullptr) pixels->push_back(static_cast<std::uint32_t>(row + u));
    }
  }
}

}  // namespace fr
