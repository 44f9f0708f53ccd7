#include "remote_server/objects/geometric_segmenter.h"

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/units.h"
#include "core/validate.h"

namespace fr::objects {

const char* ObjectKindToString(ObjectKind k) {
  switch (k) {
    case ObjectKind::kBackground:
      return "background";
    case ObjectKind::kSemantic:
      return "semantic";
    case ObjectKind::kGeometric:
      return "geometric";
    case ObjectKind::kStructure:
      return "structure";
  }
  return "?";
}

GeometricSegmenter::GeometricSegmenter(const GeometricSegmenterOptions& options)
    : options_(options) {}

GeometricSegmentation GeometricSegmenter::Segment(const recon::PyramidLevel& level) const {
  GeometricSegmentation out;
  const cv::Mat& V = level.vertex;
  const cv::Mat& N = level.normal;
  const int rows = V.rows, cols = V.cols;
  out.edges = cv::Mat(rows, cols, CV_8U, cv::Scalar(255));
  const float cos_concave = std::cos(DegToRad(options_.concave_angle_deg));
  const int r = options_.window_radius, step = std::max(1, options_.step);
  // Hot path: row pointers, and no normalisation of d_i — the convexity test (n_i − n)·d_i > 0
  // only needs its sign. Measured on ICL 640×480, 2 cores: 22 ms with cv::Mat::at and a sqrt
  // per neighbour, 10 ms like this (edge map + opening + connected components).
  cv::parallel_for_(cv::Range(0, rows), [&](const cv::Range& range) {
    for (int y = range.start; y < range.end; ++y) {
      std::uint8_t* e = out.edges.ptr<std::uint8_t>(y);
      const cv::Vec3f* vrow = V.ptr<cv::Vec3f>(y);
      const cv::Vec3f* nrow = N.ptr<cv::Vec3f>(y);
      for (int x = 0; x < cols; ++x) {
        const cv::Vec3f& v = vrow[x];
        const cv::Vec3f& n = nrow[x];
        if (v[2] <= 0.0f || (n[0] == 0.0f && n[1] == 0.0f && n[2] == 0.0f)) continue;
        const float depth_limit =
            options_.depth_threshold_m + options_.depth_threshold_per_m * (v[2] - 1.0f);
        float phi_c = 1.0f, phi_d = 0.0f;
        for (int dy = -r; dy <= r; dy += step) {
          const int yy = y + dy;
          if (yy < 0 || yy >= rows) continue;
          const cv::Vec3f* vr = V.ptr<cv::Vec3f>(yy);
          const cv::Vec3f* nr = N.ptr<cv::Vec3f>(yy);
          for (int dx = -r; dx <= r; dx += step) {
            const int xx = x + dx;
            if (xx < 0 || xx >= cols || (dx == 0 && dy == 0)) continue;
            const cv::Vec3f& vi = vr[xx];
            const cv::Vec3f& ni = nr[xx];
            if (vi[2] <= 0.0f) continue;
            const cv::Vec3f diff = vi - v;
            phi_d = std::max(phi_d, std::fabs(diff.dot(n)));  // Eq. 4.5
            if (ni[0] == 0.0f && ni[1] == 0.0f && ni[2] == 0.0f) continue;
            const float convex = (ni - n).dot(diff);                 // Eq. 4.2 / 4.3 (sign only)
            if (convex <= 0.0f) phi_c = std::min(phi_c, ni.dot(n));  // Eq. 4.4
          }
        }
        if (phi_c >= cos_concave && phi_d <= depth_limit) e[x] = 0;
      }
    }
  });
  if (options_.open_edges) {
    // Depth quantisation leaves isolated edge specks inside surfaces; real edges are as wide as
    // the window and survive a 3×3 opening.
    cv::morphologyEx(out.edges, out.edges, cv::MORPH_OPEN, cv::Mat());
  }
  cv::Mat inside = out.edges == 0, labels, stats, centroids;
  const int count = cv::connectedComponentsWithStats(inside, labels, stats, centroids, 8, CV_32S);
  std::vector<int> remap(static_cast<std::size_t>(count), 0);
  for (int l = 1; l < count; ++l) {
    const int area = stats.at<int>(l, cv::CC_STAT_AREA);
    if (area < options_.min_area) continue;
    GeometricSegment s;
    s.label = static_cast<int>(out.segments.size()) + 1;
    s.area = area;
    s.box = cv::Rect(stats.at<int>(l, cv::CC_STAT_LEFT), stats.at<int>(l, cv::CC_STAT_TOP),
                     stats.at<int>(l, cv::CC_STAT_WIDTH), stats.at<int>(l, cv::CC_STAT_HEIGHT));
    remap[static_cast<std::size_t>(l)] = s.label;
    out.segments.push_back(s);
  }
  out.labels = cv::Mat(rows, cols, CV_32S);
  for (int y = 0; y < rows; ++y) {
    const int* in = labels.ptr<int>(y);
    int* o = out.labels.ptr<int>(y);
    for (int x = 0; x < cols; ++x) o[x] = remap[static_cast<std::size_t>(in[x])];
  }
  return out;
}

Status GeometricSegmenterOptions::Validate() const {
  FR_RETURN_IF_ERROR(RequireInRange("geometry.window_radius", window_radius, 1, 16));
  FR_RETURN_IF_ERROR(RequireInRange("geometry.step", step, 1, 16));
  FR_RETURN_IF_ERROR(RequireInRange("geometry.concave_angle_deg", concave_angle_deg, 0.0, 180.0));
  FR_RETURN_IF_ERROR(RequirePositive("geometry.depth_threshold_m", depth_threshold_m));
  FR_RETURN_IF_ERROR(RequireNonNegative("geometry.depth_threshold_per_m", depth_threshold_per_m));
  return RequireNonNegative("geometry.min_area", min_area);
}

}  // namespace fr::objects
