#include "bench/render_truth.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "core/camera_geometry.h"
#include "core/units.h"
#include "remote_server/sources/back_projection.h"

namespace fr::bench {
namespace {

// Eye `e`'s pixel (u, v) of its viewport as the unit ray in the world frame.
Eigen::Vector3f PixelRay(const gl::EyeView& e, const CameraIntrinsics& k, int u, int v) {
  const Eigen::Vector3d n = PixelToNormalised(k, u, v).homogeneous();
  return (e.T_world_eye.linear() * n.cast<float>()).normalized();
}

void Blank(int width, int height, TruthImage* t) {
  t->rgb = cv::Mat(height, width, CV_8UC3, cv::Scalar(0, 0, 0));
  t->depth_m = cv::Mat(height, width, CV_32FC1, cv::Scalar(0));
}

struct MeshVertex {
  Eigen::Vector3f p_eye;  // eye frame
  float u = 0, v = 0;     // pixel of the viewport
  Eigen::Vector3f rgb;
};

// Draws one triangle into the eye's viewport [x0, x0 + k.width) of `out` with a depth test:
// pixel centres inside it (edge functions; a shared edge drawn once by the top-left rule),
// depth and colour interpolated perspective-correctly (1/z and c/z are affine on the screen).
void RasteriseTriangle(const MeshVertex& a, const MeshVertex& b, const MeshVertex& c,
                       const CameraIntrinsics& k, int x0, TruthImage* out) {
  const float area = (b.u - a.u) * (c.v - a.v) - (b.v - a.v) * (c.u - a.u);
  if (!(std::abs(area) > 1e-12f)) return;
  const int u_lo = std::max(0, static_cast<int>(std::ceil(std::min({a.u, b.u, c.u}))));
  const int u_hi = std::min(k.width - 1, static_cast<int>(std::floor(std::max({a.u, b.u, c.u}))));
  const int v_lo = std::max(0, static_cast<int>(std::ceil(std::min({a.v, b.v, c.v}))));
  const int v_hi = std::min(k.height - 1, static_cast<int>(std::floor(std::max({a.v, b.v, c.v}))));
  if (u_lo > u_hi || v_lo > v_hi) return;
  const float inv_area = 1.0f / area;
  const float iz[3] = {1.0f / a.p_eye.z(), 1.0f / b.p_eye.z(), 1.0f / c.p_eye.z()};
  // Edge function of the edge p -> q at pixel (x, y), oriented so that inside is >= 0.
  auto edge = [&](const MeshVertex& p, const MeshVertex& q, float x, float y) {
    return ((q.u - p.u) * (y - p.v) - (q.v - p.v) * (x - p.u)) * inv_area;
  };
  // Top-left rule on the oriented edges: a pixel centre exactly on an edge belongs to one side.
  auto owns = [&](const MeshVertex& p, const MeshVertex& q) {
    const float dx = (q.u - p.u) * (area > 0 ? 1.0f : -1.0f);
    const float dy = (q.v - p.v) * (area > 0 ? 1.0f : -1.0f);
    return dy < 0 || (dy == 0 && dx > 0);
  };
  const bool own_bc = owns(b, c), own_ca = owns(c, a), own_ab = owns(a, b);
  for (int v = v_lo; v <= v_hi; ++v) {
    auto* depth = out->depth_m.ptr<float>(v) + x0;
    auto* rgb = out->rgb.ptr<cv::Vec3b>(v) + x0;
    for (int u = u_lo; u <= u_hi; ++u) {
      const float x = static_cast<float>(u), y = static_cast<float>(v);
      const float wa = edge(b, c, x, y), wb = edge(c, a, x, y), wc = edge(a, b, x, y);
      if (wa < 0 || wb < 0 || wc < 0) continue;
      if ((wa == 0 && !own_bc) || (wb == 0 && !own_ca) || (wc == 0 && !own_ab)) continue;
      const float inv_z = wa * iz[0] + wb * iz[1] + wc * iz[2];
      const float z = 1.0f / inv_z;
      if (depth[u] != 0.0f && depth[u] <= z) continue;
      depth[u] = z;
      const Eigen::Vector3f colour =
          z * (wa * iz[0] * a.rgb + wb * iz[1] * b.rgb + wc * iz[2] * c.rgb);
      for (int ch = 0; ch < 3; ++ch) {
        rgb[u][ch] = static_cast<std::uint8_t>(std::clamp(std::lround(colour[ch]), 0L, 255L));
      }
    }
  }
}

}  // namespace

std::size_t TruthImage::covered_px() const {
  return depth_m.empty() ? 0 : static_cast<std::size_t>(cv::countNonZero(depth_m));
}

TruthImage RayCastTruth(const SyntheticScene& scene, double t_s,
                        const std::vector<gl::EyeView>& eyes, int width, int height) {
  TruthImage t;
  Blank(width, height, &t);
  for (const gl::EyeView& e : eyes) {
    cv::Mat rgb, depth;
    scene.Render(t_s, e.T_world_eye.cast<double>(), e.Pinhole(), &rgb, &depth, nullptr);
    rgb.copyTo(t.rgb(cv::Rect(e.x, 0, e.width, e.height)));
    depth.copyTo(t.depth_m(cv::Rect(e.x, 0, e.width, e.height)));
  }
  return t;
}

void MaskByCaptureVisibility(const std::vector<gl::EyeView>& eyes, const CaptureVisibility& c,
                             TruthImage* truth) {
  const Eigen::Isometry3f T_camera_world = c.T_world_camera.inverse();
  const CameraIntrinsics& kc = c.intrinsics;
  const bool measured = !c.measured_depth_m.empty();
  auto seen_at = [&](int u, int v, float z) {
    if (u < 0 || v < 0 || u >= kc.width || v >= kc.height) return false;
    const float d = c.exact_depth_m.at<float>(v, u);
    if (d <= 0.0f || std::abs(d - z) > c.relative_tolerance * z + c.absolute_tolerance_m) {
      return false;
    }
    return !measured || c.measured_depth_m.at<float>(v, u) > 0.0f;
  };
  for (const gl::EyeView& e : eyes) {
    const CameraIntrinsics k = e.Pinhole();
    for (int v = 0; v < e.height; ++v) {
      auto* depth = truth->depth_m.ptr<float>(v) + e.x;
      auto* rgb = truth->rgb.ptr<cv::Vec3b>(v) + e.x;
      for (int u = 0; u < e.width; ++u) {
        if (depth[u] <= 0.0f) continue;
        const Eigen::Vector3d n = PixelToNormalised(k, u, v).homogeneous();
        const Eigen::Vector3f p_world = e.T_world_eye * (n.cast<float>() * depth[u]);
        const Eigen::Vector3f p = T_camera_world * p_world;
        bool seen = false;
        if (p.z() > 0.0f) {
          const Eigen::Vector2d px = ProjectToPixel(kc, p.cast<double>());
          const int u0 = static_cast<int>(std::floor(px.x())),
                    v0 = static_cast<int>(std::floor(px.y()));
          seen = seen_at(u0, v0, p.z()) || seen_at(u0 + 1, v0, p.z()) ||
                 seen_at(u0, v0 + 1, p.z()) || seen_at(u0 + 1, v0 + 1, p.z());
        }
        if (!seen) depth[u] = 0.0f, rgb[u] = cv::Vec3b(0, 0, 0);
      }
    }
  }
}

TruthImage DepthMeshTruth(const RgbdFrame& frame, const std::vector<gl::EyeView>& eyes, int width,
                          int height, const DepthMeshOptions& o) {
  TruthImage t;
  Blank(width, height, &t);
  PointCloud cloud;
  std::vector<std::uint32_t> pixels;
  BackProjector(frame.intrinsics).Project(frame, {}, &cloud, &pixels);
  const int w = frame.width(), h = frame.height();
  std::vector<int> index(static_cast<std::size_t>(w) * h, -1);
  for (std::size_t i = 0; i < pixels.size(); ++i) index[pixels[i]] = static_cast<int>(i);
  for (const gl::EyeView& e : eyes) {
    const CameraIntrinsics k = e.Pinhole();
    const Eigen::Isometry3f T_eye_world = e.T_world_eye.inverse();
    std::vector<MeshVertex> vertices(cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      MeshVertex& m = vertices[i];
      m.p_eye = T_eye_world * cloud.positions[i];
      const float z = std::max(m.p_eye.z(), 1e-6f);
      m.u = static_cast<float>(k.fx * m.p_eye.x() / z + k.cx);
      m.v = static_cast<float>(k.fy * m.p_eye.y() / z + k.cy);
      m.rgb = Eigen::Vector3f(cloud.colours_rgb[i][0], cloud.colours_rgb[i][1],
                              cloud.colours_rgb[i][2]);
    }
    auto depth_of = [&](int i) {
      return frame.depth_m.at<float>(static_cast<int>(pixels[i] / w),
                                     static_cast<int>(pixels[i] % w));
    };
    auto draw = [&](int ia, int ib, int ic) {
      if (ia < 0 || ib < 0 || ic < 0) return;
      const float za = depth_of(ia), zb = depth_of(ib), zc = depth_of(ic);
      const float lo = std::min({za, zb, zc}), hi = std::max({za, zb, zc});
      if (hi - lo > o.max_relative_step * lo) return;
      const MeshVertex &a = vertices[ia], &b = vertices[ib], &c = vertices[ic];
      if (a.p_eye.z() < o.near_m || b.p_eye.z() < o.near_m || c.p_eye.z() < o.near_m) return;
      RasteriseTriangle(a, b, c, k, e.x, &t);
    };
    for (int v = 0; v + 1 < h; ++v) {
      for (int u = 0; u + 1 < w; ++u) {
        const std::size_t p = static_cast<std::size_t>(v) * w + u;
        const int i00 = index[p], i10 = index[p + 1], i01 = index[p + w], i11 = index[p + w + 1];
        draw(i00, i10, i01);
        draw(i10, i11, i01);
      }
    }
  }
  return t;
}

cv::Mat EccentricityImage(const std::vector<gl::EyeView>& eyes, int width, int height,
                          const Eigen::Vector3f& gaze_direction) {
  cv::Mat out(height, width, CV_32FC1, cv::Scalar(180.0f));
  const Eigen::Vector3f g = gaze_direction.normalized();
  for (const gl::EyeView& e : eyes) {
    const CameraIntrinsics k = e.Pinhole();
    for (int v = 0; v < e.height; ++v) {
      auto* row = out.ptr<float>(v) + e.x;
      for (int u = 0; u < e.width; ++u) {
        const float c = std::clamp(PixelRay(e, k, u, v).dot(g), -1.0f, 1.0f);
        row[u] = static_cast<float>(RadToDeg(std::acos(c)));
      }
    }
  }
  return out;
}

}  // namespace fr::bench
