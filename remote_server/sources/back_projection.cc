#include "remote_server/sources/back_projection.h"
#include "core/validate.h"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace fr {

void BackProjector::Project(const RgbdFrame& frame, const BackProjectionOptions& options,
                            PointCloud* out, std::vector<std::uint32_t>* pixels) const {
  if (pixels != nullptr) pixels->clear();
  assert(frame.width() == intrinsics().width && frame.height() == intrinsics().height);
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
      if (!rays_.valid(row + u)) continue;
      const Eigen::Vector3f p_cam = rays_.Point(row + u, d);
      out->positions.push_back(to_world ? Eigen::Vector3f(R * p_cam + t) : p_cam);
      out->colours_rgb.push_back({rgb[u][0], rgb[u][1], rgb[u][2]});
      if (pixels != nullptr) pixels->push_back(static_cast<std::uint32_t>(row + u));
    }
  }
}

CaptureSpacing BackProjector::Spacing(const RgbdFrame& frame,
                                      const BackProjectionOptions& options) const {
  const bool to_world = options.world_frame && frame.T_world_camera.has_value();
  const Eigen::Isometry3f T =
      to_world ? frame.T_world_camera->cast<float>() : Eigen::Isometry3f::Identity();
  const CameraIntrinsics& k = intrinsics();
  const float focal = static_cast<float>(0.5 * (k.fx + k.fy)) / std::max(1, options.stride);
  return CaptureSpacing::Of(T, focal);
}

Status BackProjectionOptions::Validate() const {
  FR_RETURN_IF_ERROR(RequireNonNegative("projection.min_depth_m", min_depth_m));
  if (!(max_depth_m > min_depth_m)) {
    return InvalidArgumentError("projection.max_depth_m must exceed min_depth_m");
  }
  return RequireInRange("projection.stride", stride, 1, 64);
}

}  // namespace fr
