#include "remote_server/sources/lens_distortion.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

namespace fr {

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
        const Eigen::Vector2d x = PixelToNormalised(k, u, v);
        if (x.squaredNorm() >= max_r2) {
          mx[u] = my[u] = -1.0f;  // outside the model: the border value
          continue;
        }
        const Eigen::Vector2d d = NormalisedToPixel(k, DistortNormalised(k, x));
        mx[u] = static_cast<float>(d.x());
        my[u] = static_cast<float>(d.y());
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
