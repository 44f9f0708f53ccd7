#include "remote_server/sources/rgbd_frame.h"

#include <limits>

namespace fr {

DepthStats ComputeDepthStats(const cv::Mat& depth_m) {
  DepthStats s;
  s.total_pixels = static_cast<std::int64_t>(depth_m.total());
  float lo = std::numeric_limits<float>::max(), hi = 0.0f;
  for (int v = 0; v < depth_m.rows; ++v) {
    const float* row = depth_m.ptr<float>(v);
    for (int u = 0; u < depth_m.cols; ++u) {
      if (row[u] > 0.0f) {
        ++s.valid_pixels;
        lo = std::min(lo, row[u]);
        hi = std::max(hi, row[u]);
      }
    }
  }
  if (s.valid_pixels > 0) s.min_m = lo, s.max_m = hi;
  return s;
}

}  // namespace fr
