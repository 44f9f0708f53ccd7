#include "remote_server/sources/colour_registration.h"

#include <algorithm>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace fr {

ColourCamera SevenScenesKinectColourCamera(int width, int height) {
  ColourCamera c;
  c.intrinsics.width = width;
  c.intrinsics.height = height;
  // The focal length is the 640-pixel-wide image's; smaller exports scale it.
  c.intrinsics.fx = c.intrinsics.fy = 525.0 * width / 640.0;
  c.intrinsics.cx = 0.5 * width;
  c.intrinsics.cy = 0.5 * height;
  Eigen::Matrix4d T;
  T << 9.9996518012567637e-01, 2.6765126468950343e-03, -7.9041012313000904e-03,
      -2.5558943178152542e-02,  //
      -2.7409311281316700e-03, 9.9996302803027592e-01, -8.1504520778013286e-03,
      1.0109636268061706e-04,  //
      7.8819942130445332e-03, 8.1718328771890631e-03, 9.9993554558014031e-01,
      2.0318321729487039e-03,  //
      0, 0, 0, 1;
  c.T_colour_depth.matrix() = T;
  return c;
}

ColourRegistration::ColourRegistration(const CameraIntrinsics& depth, const ColourCamera& colour)
    : rays_(depth), colour_(colour) {
  R_ = colour.T_colour_depth.linear().cast<float>();
  t_ = colour.T_colour_depth.translation().cast<float>();
  // X_c = R (z ray) + t = z (R ray) + t: the rotated rays are the same for every frame
  // (reconstruction_bench BM_ColourRegistration: 5.4 -> 2.5 ms a 640x480 frame).
  const std::size_t n = static_cast<std::size_t>(depth.width) * depth.height;
  rotated_rays_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    rotated_rays_[i] =
        rays_.valid(i) ? Eigen::Vector3f(R_ * rays_.Point(i, 1.0f)) : Eigen::Vector3f::Zero();
  }
}

namespace {

// The median of the frame's valid depths from every 7th pixel (a stride prime to the row
// length, so that it does not sample the same columns): the depth a pixel without one is
// registered at.
float MedianDepth(const cv::Mat& depth_m) {
  std::vector<float> valid;
  const float* d = depth_m.ptr<float>(0);
  const std::size_t n = depth_m.total();
  valid.reserve(n / 7 + 1);
  for (std::size_t i = 0; i < n; i += 7) {
    if (d[i] > 0.0f) valid.push_back(d[i]);
  }
  if (valid.empty()) return 2.0f;
  auto mid = valid.begin() + static_cast<std::ptrdiff_t>(valid.size() / 2);
  std::nth_element(valid.begin(), mid, valid.end());
  return *mid;
}

}  // namespace

StatusOr<cv::Mat> ColourRegistration::Apply(const cv::Mat& rgb, const cv::Mat& depth_m,
                                            const std::string& what) const {
  const CameraIntrinsics& dk = rays_.intrinsics();
  const CameraIntrinsics& ck = colour_.intrinsics;
  if (rgb.type() != CV_8UC3 || rgb.cols != ck.width || rgb.rows != ck.height) {
    return InvalidArgumentError(what + ": colour image is " + std::to_string(rgb.cols) + "x" +
                                std::to_string(rgb.rows) + ", the colour camera's is " +
                                std::to_string(ck.width) + "x" + std::to_string(ck.height));
  }
  if (depth_m.type() != CV_32FC1 || depth_m.cols != dk.width || depth_m.rows != dk.height ||
      !depth_m.isContinuous()) {
    return InvalidArgumentError(what + ": depth image is " + std::to_string(depth_m.cols) + "x" +
                                std::to_string(depth_m.rows) + ", the depth camera's is " +
                                std::to_string(dk.width) + "x" + std::to_string(dk.height));
  }
  const float fill_z = MedianDepth(depth_m);
  cv::Mat map_x(dk.height, dk.width, CV_32FC1), map_y(dk.height, dk.width, CV_32FC1);
  const bool lens = ck.HasDistortion();
  const PinholeProjection colour_pinhole(ck);
  const float* depth = depth_m.ptr<float>(0);
  float* mx = map_x.ptr<float>(0);
  float* my = map_y.ptr<float>(0);
  const std::size_t n = depth_m.total();
  for (std::size_t i = 0; i < n; ++i) {
    mx[i] = my[i] = -1.0f;
    if (!rays_.valid(i)) continue;  // a pixel no lens ray reaches
    const Eigen::Vector3f& ray = rotated_rays_[i];
    const float z = depth[i] > 0.0f ? depth[i] : fill_z;
    const Eigen::Vector3f p = z * ray + t_;
    if (!(p.z() > 0.0f)) continue;
    Eigen::Vector2f uv;
    if (lens) {
      const Eigen::Vector2d x_d =
          DistortNormalised(ck, Eigen::Vector2d(p.x() / p.z(), p.y() / p.z()));
      uv = NormalisedToPixel(ck, x_d).cast<float>();
    } else {
      uv = colour_pinhole.Project(p);
    }
    mx[i] = uv.x();
    my[i] = uv.y();
  }
  cv::Mat out;
  // Rays that leave the colour image by a pixel or two at the border take the edge's colour.
  cv::remap(rgb, out, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  return out;
}

}  // namespace fr
